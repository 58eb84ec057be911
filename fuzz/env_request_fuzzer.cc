// libFuzzer target over the env server's request handling without the
// transport: random bytes parsed as SessionRequest / ResetRequest /
// StepRequest / CloseRequest and handed to the EnvCore the gRPC service uses
// (AnswerSessionRequest for the stream, EnvCore::Reset/Step/Close for the
// unary RPCs). Every answer must be OK or one of the client-error codes with
// a message, OK answers must match the request's length, and the registry
// must stay consistent: the sanitizers and AEROPILOT_FUZZ_CHECK catch the rest.
//
// Input: frames of [kind byte][2-byte little-endian length][message bytes];
// kind % 4: 0 Session message, 1 unary Reset, 2 unary Step, 3 unary Close.
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstring>
#include <memory>
#include <string>
#include <thread>

#include "aeropilot/v1/env.pb.h"
#include "fuzz/fuzz_check.h"
#include "server/env/config.h"
#include "server/env/env_core.h"
#include "server/env/env_service.h"

namespace {

using namespace aeropilot;

// Small limits so inputs reach them: per-server, per-session and batch limits.
env::EnvServerConfig FuzzConfig() {
  env::EnvServerConfig config;
  config.threads = 1;
  config.limits.max_episodes = 64;
  config.limits.max_episodes_per_session = 16;
  config.limits.max_batch = 24;
  config.limits.idle_expiry_s = 1e-6;  // ReapExpired after each input frees every unary episode
  config.reaper_interval_s = 3600;     // ... and the reaper thread stays out of the way
  config.inline_substeps = 40;         // bigger batches go through the scheduler
  return config;
}

env::EnvCore& Core() {
  static env::EnvCore* core = new env::EnvCore(FuzzConfig());  // lives for the process
  return *core;
}

bool IsClientError(absl::StatusCode code) {
  switch (code) {
    case absl::StatusCode::kInvalidArgument:
    case absl::StatusCode::kNotFound:
    case absl::StatusCode::kResourceExhausted:
    case absl::StatusCode::kFailedPrecondition:
    case absl::StatusCode::kOutOfRange:
    case absl::StatusCode::kAlreadyExists:
      return true;
    default:
      return false;
  }
}

void CheckStatus(const absl::Status& status, const char* rpc) {
  if (status.ok()) return;
  const std::string message(status.message());
  AEROPILOT_FUZZ_CHECK(IsClientError(status.code()), "%s answered code %d: %s", rpc,
                       static_cast<int>(status.code()), message.c_str());
  // "<field>: <why>", e.g. "steps[3].action[0] (K_DC): must be finite".
  AEROPILOT_FUZZ_CHECK(message.find(": ") != std::string::npos, "%s error names no field: %s",
                       rpc, message.c_str());
}

void CheckSession(const v1::SessionRequest& request, const v1::SessionResponse& response) {
  AEROPILOT_FUZZ_CHECK(response.request_id() == request.request_id(), "request_id not echoed");
  if (response.has_error()) {
    CheckStatus(absl::Status(static_cast<absl::StatusCode>(response.error().code()),
                             response.error().message()),
                "Session");
    return;
  }
  switch (request.kind_case()) {
    case v1::SessionRequest::kReset:
      AEROPILOT_FUZZ_CHECK(response.reset().episodes_size() == request.reset().episodes_size(),
                           "Session reset count");
      break;
    case v1::SessionRequest::kStep:
      AEROPILOT_FUZZ_CHECK(response.step().results_size() == request.step().steps_size(),
                           "Session step count");
      break;
    case v1::SessionRequest::kClose:
      AEROPILOT_FUZZ_CHECK(response.close().closed() <=
                               static_cast<uint32_t>(request.close().episode_ids_size()),
                           "Session close count");
      break;
    default:
      break;
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  env::EnvCore& core = Core();
  env::Caller session;
  core.OpenSession(&session);
  size_t at = 0;
  while (at + 3 <= size) {
    const uint8_t kind = data[at] % 4;
    const size_t length = std::min<size_t>(data[at + 1] | (data[at + 2] << 8), size - at - 3);
    const uint8_t* bytes = data + at + 3;
    at += 3 + length;
    const int n = static_cast<int>(length);
    switch (kind) {
      case 0: {
        v1::SessionRequest request;
        if (!request.ParseFromArray(bytes, n)) break;
        v1::SessionResponse response;
        env::AnswerSessionRequest(core, session, request, &response);
        CheckSession(request, response);
        break;
      }
      case 1: {
        v1::ResetRequest request;
        if (!request.ParseFromArray(bytes, n)) break;
        v1::ResetResponse response;
        const absl::Status status = core.Reset(request, core.unary_caller(), &response);
        CheckStatus(status, "Reset");
        if (status.ok()) {
          AEROPILOT_FUZZ_CHECK(response.episodes_size() == request.episodes_size(), "Reset count");
        }
        break;
      }
      case 2: {
        v1::StepRequest request;
        if (!request.ParseFromArray(bytes, n)) break;
        v1::StepResponse response;
        const absl::Status status = core.Step(request, core.unary_caller(), &response);
        CheckStatus(status, "Step");
        if (status.ok()) {
          AEROPILOT_FUZZ_CHECK(response.results_size() == request.steps_size(), "Step count");
        }
        break;
      }
      case 3: {
        v1::CloseRequest request;
        if (!request.ParseFromArray(bytes, n)) break;
        v1::CloseResponse response;
        CheckStatus(core.Close(request, core.unary_caller(), &response), "Close");
        break;
      }
    }
  }
  core.EndSession(session);
  // The expiry is 1 us: an episode touched in the last microsecond survives
  // one reap, never a few.
  for (int i = 0; i < 3 && core.live_episodes() > 0; ++i) {
    std::this_thread::sleep_for(std::chrono::microseconds(2));
    core.ReapExpired();
  }
  // Nothing outlives an input: the stream's episodes went with EndSession,
  // the unary ones with the (immediate) idle expiry.
  AEROPILOT_FUZZ_CHECK(core.live_episodes() == 0, "%u episodes left behind",
                       core.live_episodes());
  return 0;
}
