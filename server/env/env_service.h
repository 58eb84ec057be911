// EnvService on gRPC's callback API: unary GetSpec / Reset / Step / Close /
// Stats and the bidirectional Session stream, all over one EnvCore.
#pragma once

#include <atomic>

#include "aeropilot/v1/env.grpc.pb.h"
#include "server/env/env_core.h"

namespace aeropilot::env {

class EnvServiceImpl final : public v1::EnvService::CallbackService {
 public:
  explicit EnvServiceImpl(EnvCore* core);

  grpc::ServerUnaryReactor* GetSpec(grpc::CallbackServerContext* context,
                                    const v1::GetSpecRequest* request,
                                    v1::GetSpecResponse* response) override;
  grpc::ServerUnaryReactor* Reset(grpc::CallbackServerContext* context,
                                  const v1::ResetRequest* request,
                                  v1::ResetResponse* response) override;
  grpc::ServerUnaryReactor* Step(grpc::CallbackServerContext* context,
                                 const v1::StepRequest* request,
                                 v1::StepResponse* response) override;
  grpc::ServerUnaryReactor* Close(grpc::CallbackServerContext* context,
                                  const v1::CloseRequest* request,
                                  v1::CloseResponse* response) override;
  grpc::ServerUnaryReactor* Stats(grpc::CallbackServerContext* context,
                                  const v1::StatsRequest* request,
                                  v1::StatsResponse* response) override;
  grpc::ServerBidiReactor<v1::SessionRequest, v1::SessionResponse>* Session(
      grpc::CallbackServerContext* context) override;

 private:
  EnvCore* core_;
};

// Answers one Session message into `response` (request_id echoed; an error
// becomes an in-band Error). Exposed for tests.
void AnswerSessionRequest(EnvCore& core, Caller& caller, const v1::SessionRequest& request,
                          v1::SessionResponse* response);

}  // namespace aeropilot::env
