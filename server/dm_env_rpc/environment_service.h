// DeepMind's dm_env_rpc protocol (service dm_env_rpc.v1.Environment, one
// bidirectional Process stream per connection) as a transport of the env
// server, over the same env core as aeropilot.v1.EnvService. Each stream is an
// EnvironmentStream (its protocol rules are there; docs/protocol.md has the
// user's view).
#pragma once

#include <memory>

#include <grpcpp/impl/service_type.h>

#include "dm_env_rpc/v1/dm_env_rpc.grpc.pb.h"
#include "server/env/env_core.h"

namespace aeropilot::dm_env_rpc {

namespace proto = ::dm_env_rpc::v1;  // the generated protocol

class EnvironmentService final : public proto::Environment::CallbackService {
 public:
  explicit EnvironmentService(env::EnvCore* core) : core_(core) {}

  grpc::ServerBidiReactor<proto::EnvironmentRequest,
                          proto::EnvironmentResponse>*
  Process(grpc::CallbackServerContext* context) override;

 private:
  env::EnvCore* core_;
};

// The service over `core`, as the env server's AddService takes it.
std::unique_ptr<grpc::Service> MakeEnvironmentService(env::EnvCore* core);

}  // namespace aeropilot::dm_env_rpc
