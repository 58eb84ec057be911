#include "server/dm_env_rpc/environment_stream.h"

#include <utility>
#include <vector>

#include <absl/strings/str_cat.h>
#include <absl/strings/string_view.h>
#include <spdlog/spdlog.h>

#include "server/dm_env_rpc/specs.h"
#include "server/dm_env_rpc/world_settings.h"

namespace aeropilot::dm_env_rpc {
namespace {

// The env core's answer with `context` before its message (the code kept).
absl::Status FromCore(const absl::Status& status, absl::string_view context) {
  if (status.ok()) return status;
  return absl::Status(status.code(), absl::StrCat(context, status.message()));
}

absl::Status NotJoined(absl::string_view request) {
  return absl::FailedPreconditionError(
      absl::StrCat(request, ": not joined to a world (CreateWorld, then JoinWorld)"));
}

}  // namespace

google::rpc::Status ToRpcStatus(const absl::Status& status) {
  google::rpc::Status rpc;
  rpc.set_code(static_cast<int32_t>(status.code()));
  rpc.set_message(std::string(status.message()));
  return rpc;
}

EnvironmentStream::EnvironmentStream(env::EnvCore& core) : core_(core) {
  core_.OpenSession(&caller_);
}

EnvironmentStream::~EnvironmentStream() { End(); }

void EnvironmentStream::End() {
  if (ended_) return;
  ended_ = true;
  joined_ = nullptr;
  worlds_.clear();
  core_.EndSession(caller_);
}

void EnvironmentStream::Answer(const proto::EnvironmentRequest& request,
                               proto::EnvironmentResponse* response) {
  absl::Status status;
  switch (request.payload_case()) {
    case proto::EnvironmentRequest::kCreateWorld:
      status = CreateWorld(request.create_world(), response->mutable_create_world());
      break;
    case proto::EnvironmentRequest::kJoinWorld:
      status = JoinWorld(request.join_world(), response->mutable_join_world());
      break;
    case proto::EnvironmentRequest::kStep:
      status = Step(request.step(), response->mutable_step());
      break;
    case proto::EnvironmentRequest::kReset:
      status = Reset(request.reset(), response->mutable_reset());
      break;
    case proto::EnvironmentRequest::kResetWorld:
      status = ResetWorld(request.reset_world());
      if (status.ok()) response->mutable_reset_world();
      break;
    case proto::EnvironmentRequest::kLeaveWorld:
      joined_ = nullptr;  // not joined: a no-op, as dm_env_rpc asks
      response->mutable_leave_world();
      break;
    case proto::EnvironmentRequest::kDestroyWorld:
      status = DestroyWorld(request.destroy_world());
      if (status.ok()) response->mutable_destroy_world();
      break;
    case proto::EnvironmentRequest::kExtension:
      status = absl::UnimplementedError("extension: this server has no extensions");
      break;
    case proto::EnvironmentRequest::PAYLOAD_NOT_SET:
      status = absl::InvalidArgumentError(
          "payload: not set (send one of create_world, join_world, step, reset, reset_world, "
          "leave_world, destroy_world)");
      break;
  }
  if (!status.ok()) {
    spdlog::debug("dm_env_rpc request rejected: {}", status.ToString());
    *response->mutable_error() = ToRpcStatus(status);  // replaces any partial answer
  }
}

absl::Status EnvironmentStream::CreateWorld(const proto::CreateWorldRequest& request,
                                            proto::CreateWorldResponse* response) {
  const absl::StatusOr<v1::EpisodeOptions> options = MergeSettings({}, request.settings());
  if (!options.ok()) return options.status();
  v1::ResetRequest reset;
  *reset.add_episodes()->mutable_options() = *options;  // episode_id 0: a new episode
  v1::ResetResponse created;
  if (absl::Status s = FromCore(core_.Reset(reset, caller_, &created), "CreateWorld: ");
      !s.ok()) {
    return s;
  }
  World world;
  world.episode = created.episodes(0).episode_id();
  world.options = *options;
  world.mode = ActionModeOf(*options);
  std::string name = absl::StrCat("world-", world.episode);
  response->set_world_name(name);
  worlds_.emplace(std::move(name), std::move(world));
  return absl::OkStatus();
}

absl::Status EnvironmentStream::JoinWorld(const proto::JoinWorldRequest& request,
                                          proto::JoinWorldResponse* response) {
  if (!request.settings().empty()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "settings.", request.settings().begin()->first,
        ": JoinWorld takes no settings (episode options are world settings: CreateWorld, "
        "ResetWorld, Reset)"));
  }
  const absl::StatusOr<World*> world = FindWorld(request.world_name());
  if (!world.ok()) return world.status();
  if (joined_ != nullptr) {
    return absl::FailedPreconditionError(
        absl::StrCat("world_name: this stream is already joined to a world; it joins one at a "
                     "time (LeaveWorld first)"));
  }
  joined_ = *world;
  joined_->running = false;
  *response->mutable_specs() = SpecsFor(joined_->mode);
  return absl::OkStatus();
}

absl::Status EnvironmentStream::Step(const proto::StepRequest& request,
                                     proto::StepResponse* response) {
  if (joined_ == nullptr) return NotJoined("Step");
  World& world = *joined_;
  if (absl::Status s = CheckRequestedObservations(world.mode, request.requested_observations());
      !s.ok()) {
    return s;
  }
  v1::EpisodeResult result;
  if (!world.running) {
    // The step that begins a sequence: a new episode; the actions are ignored.
    v1::ResetRequest reset;
    auto* item = reset.add_episodes();
    item->set_episode_id(world.episode);
    *item->mutable_options() = world.options;
    v1::ResetResponse started;
    if (absl::Status s = FromCore(core_.Reset(reset, caller_, &started), "Step: "); !s.ok()) {
      return s;
    }
    result = std::move(*started.mutable_episodes(0));
    world.running = true;
    response->set_state(proto::RUNNING);
  } else {
    const absl::StatusOr<std::vector<double>> action = ReadActions(world.mode, request.actions());
    if (!action.ok()) return action.status();
    v1::StepRequest step;
    auto* item = step.add_steps();
    item->set_episode_id(world.episode);
    item->mutable_action()->Add(action->begin(), action->end());
    v1::StepResponse stepped;
    if (absl::Status s = FromCore(core_.Step(step, caller_, &stepped), "Step: "); !s.ok()) {
      return s;
    }
    result = std::move(*stepped.mutable_results(0));
    const proto::EnvironmentStateType state = result.terminated()  ? proto::TERMINATED
                                              : result.truncated() ? proto::INTERRUPTED
                                                                   : proto::RUNNING;
    world.running = state == proto::RUNNING;
    response->set_state(state);
  }
  FillObservations(world.mode, request.requested_observations(), result,
                   response->mutable_observations());
  return absl::OkStatus();
}

absl::Status EnvironmentStream::Reset(const proto::ResetRequest& request,
                                      proto::ResetResponse* response) {
  if (joined_ == nullptr) return NotJoined("Reset");
  if (absl::Status s = MergeInto(*joined_, request.settings()); !s.ok()) return s;
  joined_->running = false;
  *response->mutable_specs() = SpecsFor(joined_->mode);
  return absl::OkStatus();
}

absl::Status EnvironmentStream::ResetWorld(const proto::ResetWorldRequest& request) {
  const absl::StatusOr<World*> world = FindWorld(request.world_name());
  if (!world.ok()) return world.status();
  if (absl::Status s = MergeInto(**world, request.settings()); !s.ok()) return s;
  (*world)->running = false;
  return absl::OkStatus();
}

absl::Status EnvironmentStream::DestroyWorld(const proto::DestroyWorldRequest& request) {
  const absl::StatusOr<World*> world = FindWorld(request.world_name());
  if (!world.ok()) return world.status();
  if (*world == joined_) {
    return absl::FailedPreconditionError(absl::StrCat(
        "world_name: '", request.world_name(), "' is joined by this stream (LeaveWorld first)"));
  }
  v1::CloseRequest close;
  close.add_episode_ids((*world)->episode);
  v1::CloseResponse closed;
  if (absl::Status s = FromCore(core_.Close(close, caller_, &closed), "DestroyWorld: ");
      !s.ok()) {
    return s;
  }
  worlds_.erase(request.world_name());
  return absl::OkStatus();
}

absl::StatusOr<EnvironmentStream::World*> EnvironmentStream::FindWorld(const std::string& name) {
  const auto it = worlds_.find(name);
  if (it == worlds_.end()) {
    return absl::NotFoundError(
        absl::StrCat("world_name: no world '", name,
                     "' on this stream (a world belongs to the stream that created it)"));
  }
  return &it->second;
}

absl::Status EnvironmentStream::MergeInto(World& world, const Settings& settings) {
  absl::StatusOr<v1::EpisodeOptions> options = MergeSettings(world.options, settings);
  if (!options.ok()) return options.status();
  if (ActionModeOf(*options) != world.mode) {
    const std::string& field = v1::EpisodeOptions::descriptor()
                                   ->FindFieldByNumber(v1::EpisodeOptions::kActionModeFieldNumber)
                                   ->name();
    return absl::InvalidArgumentError(
        absl::StrCat("settings.", field,
                     ": a world keeps the action mode it was created with (it decides the "
                     "specs); create another world for the other mode"));
  }
  world.options = *std::move(options);
  return absl::OkStatus();
}

}  // namespace aeropilot::dm_env_rpc
