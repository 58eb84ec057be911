// EnvService on gRPC's callback API: unary GetSpec / Reset / Step / Close /
// Stats and the bidirectional Session stream, all over one EnvCore.
#pragma once

#include <google/protobuf/arena.h>
#include <grpcpp/support/message_allocator.h>

#include "aeropilot/v1/env.grpc.pb.h"
#include "server/env/env_core.h"
#include "server/env/session_expiry.h"

namespace aeropilot::env {

// Arena options for request/response messages: a 4,096-episode Step
// response is ~0.6 MB in ~8,000 sub-objects; on an arena that is a handful of
// block allocations instead of thousands of mallocs and frees.
google::protobuf::ArenaOptions MessageArenaOptions();

// Gives each unary call a request and a response on one protobuf arena,
// freed as a whole when the call is done.
template <class Request, class Response>
class ArenaMessageAllocator final : public grpc::MessageAllocator<Request, Response> {
 public:
  grpc::MessageHolder<Request, Response>* AllocateMessages() override { return new Holder; }

 private:
  class Holder final : public grpc::MessageHolder<Request, Response> {
   public:
    Holder() : arena_(MessageArenaOptions()) {
      this->set_request(google::protobuf::Arena::CreateMessage<Request>(&arena_));
      this->set_response(google::protobuf::Arena::CreateMessage<Response>(&arena_));
    }
    void Release() override { delete this; }

   private:
    google::protobuf::Arena arena_;
  };
};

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
  SessionExpiry expiry_;  // of this service's Session streams
  ArenaMessageAllocator<v1::ResetRequest, v1::ResetResponse> reset_allocator_;
  ArenaMessageAllocator<v1::StepRequest, v1::StepResponse> step_allocator_;
};

// Answers one Session message into `response` (request_id echoed; an error
// becomes an in-band Error) and returns true; false (response cleared) if
// the work was deferred (caller.work.may_defer: answer it again from a
// runner without it). Exposed for tests.
bool AnswerSessionRequest(EnvCore& core, Caller& caller, const v1::SessionRequest& request,
                          v1::SessionResponse* response);

}  // namespace aeropilot::env
