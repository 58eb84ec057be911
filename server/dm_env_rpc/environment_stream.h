// One dm_env_rpc connection (a Process stream) over the env core: its worlds,
// the world it has joined and where that world's sequence stands. Answers one
// request at a time, in order, with exactly one response each; a failed
// request changes nothing and is answered with dm_env_rpc's error form
// (EnvironmentResponse.error, a google.rpc.Status with the gRPC code).
//
//   - A world is one aeropilot episode of the env core, owned by the stream
//     like a Session's episodes: CreateWorld allocates it (the server's and
//     the per-session episode limits apply; RESOURCE_EXHAUSTED), its settings
//     are episode options (world_settings.h), it is joined, reset and
//     destroyed from this stream only, and the end of the stream frees it.
//   - One world is joined at a time. The step that begins a sequence (the
//     first after JoinWorld, Reset, ResetWorld, or a TERMINATED/INTERRUPTED
//     step) starts a new episode with the world's settings (a fresh start
//     unless the settings fix it) and ignores its actions; every other step
//     flies one control step. The sim's terminated maps to TERMINATED,
//     truncated to INTERRUPTED (terminated wins), else RUNNING.
//   - Reset and ResetWorld merge their settings into the world's (for every
//     later sequence); action_mode, which decides the specs, stays as created.
#pragma once

#include <map>
#include <string>

#include <absl/status/status.h>
#include <absl/status/statusor.h>

#include "aeropilot/v1/env.pb.h"
#include "dm_env_rpc/v1/dm_env_rpc.pb.h"
#include "server/env/env_core.h"
#include "server/sim/episode_config.h"

namespace aeropilot::dm_env_rpc {

namespace proto = ::dm_env_rpc::v1;  // the generated protocol

class EnvironmentStream {
 public:
  explicit EnvironmentStream(env::EnvCore& core);
  ~EnvironmentStream();  // End()
  EnvironmentStream(const EnvironmentStream&) = delete;
  EnvironmentStream& operator=(const EnvironmentStream&) = delete;

  void Answer(const proto::EnvironmentRequest& request,
              proto::EnvironmentResponse* response);

  // Frees every world's episode; further requests are not expected. Idempotent.
  void End();

 private:
  struct World {
    env::EpisodeId episode = 0;
    v1::EpisodeOptions options;  // the settings so far (unset ones: defaults)
    sim::ActionMode mode = sim::ActionMode::kGains;
    bool running = false;  // the joined sequence is RUNNING
  };

  absl::Status CreateWorld(const proto::CreateWorldRequest& request,
                           proto::CreateWorldResponse* response);
  absl::Status JoinWorld(const proto::JoinWorldRequest& request,
                         proto::JoinWorldResponse* response);
  absl::Status Step(const proto::StepRequest& request,
                    proto::StepResponse* response);
  absl::Status Reset(const proto::ResetRequest& request,
                     proto::ResetResponse* response);
  absl::Status ResetWorld(const proto::ResetWorldRequest& request);
  absl::Status DestroyWorld(const proto::DestroyWorldRequest& request);

  absl::StatusOr<World*> FindWorld(const std::string& name);
  // The world's settings with `settings` merged in, action_mode unchanged.
  absl::Status MergeInto(World& world, const google::protobuf::Map<std::string,
                                                                   proto::Tensor>& settings);

  env::EnvCore& core_;
  env::Caller caller_;
  std::map<std::string, World> worlds_;
  World* joined_ = nullptr;  // into worlds_
  bool ended_ = false;
};

// The google.rpc.Status of a failed request (the gRPC code and the message).
google::rpc::Status ToRpcStatus(const absl::Status& status);

}  // namespace aeropilot::dm_env_rpc
