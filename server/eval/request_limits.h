// The work and the reply size an Evaluate or Robustness request may ask of
// this server, checked from the resolved episode configs before any episode
// runs (docs/limits.md publishes them). Over a limit: RESOURCE_EXHAUSTED
// naming the limit and its flag; the same request may be fine on a server
// configured with other limits.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "server/sim/episode_config.h"

namespace aeropilot::eval {

struct RequestLimits {
  // RK4 substeps (max_steps x substeps) of one episode: 1e7 is about 3.5 s
  // of CPU here (0.35 us a substep); the longest valid episode (100,000 x
  // 1,000) is 1e8.
  uint64_t max_episode_substeps = 10'000'000;
  // Their sum over a request's episodes (2e8: about 70 s of CPU), which holds
  // --max-episodes default episodes (100,000 x 200 x 5 = 1e8) with room to spare.
  uint64_t max_request_substeps = 200'000'000;
  // The encoded trajectories of a reply (include_trajectories), estimated from
  // each episode's max_steps as if none ended early. The server holds about
  // four times this while it builds the reply.
  uint64_t max_trajectory_bytes = uint64_t{64} << 20;
};

// Protobuf bytes one recorded control step can add to a reply (a State with
// every field set plus the GainVector held over it): an upper bound, measured
// on the messages themselves.
uint64_t TrajectoryBytesPerStep();

// Every episode within max_episode_substeps (the first over it is named by
// item_name(i): "scenarios[3]", "defaults"), the request within
// max_request_substeps and, with trajectories, max_trajectory_bytes; the
// request-wide limits are reported on `count_field` ("count", "samples").
absl::Status CheckRequestWork(const std::vector<sim::EpisodeConfig>& configs,
                              bool with_trajectories, const RequestLimits& limits,
                              const std::string& count_field,
                              const std::function<std::string(size_t)>& item_name);

}  // namespace aeropilot::eval
