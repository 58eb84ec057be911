// The work and reply limits of an eval request (server/eval/request_limits.h):
// exactly at a limit passes, one over is RESOURCE_EXHAUSTED naming the limit
// and its flag and the item; the trajectory estimate is an upper bound of
// what a reply really encodes.
#include "server/eval/request_limits.h"

#include <gtest/gtest.h>

#include "aeropilot/v1/eval.pb.h"
#include "server/protocol/episode_result.h"
#include "server/sim/episode.h"

namespace aeropilot::eval {
namespace {

sim::EpisodeConfig Config(int max_steps, int substeps) {
  sim::EpisodeConfig c;
  c.max_steps = max_steps;
  c.substeps = substeps;
  return c;
}

std::string Item(size_t i) { return "scenarios[" + std::to_string(i) + "]"; }

TEST(RequestLimits, OneEpisodeOverItsLimitIsNamed) {
  RequestLimits l;
  l.max_episode_substeps = 1000;
  EXPECT_TRUE(CheckRequestWork({Config(100, 10), Config(200, 5)}, false, l, "count", Item).ok());
  const absl::Status s = CheckRequestWork({Config(100, 10), Config(1001, 1)}, false, l, "count", Item);
  EXPECT_EQ(s.code(), absl::StatusCode::kResourceExhausted);
  EXPECT_EQ(s.message(),
            "scenarios[1]: max_steps 1001 x substeps 1 = 1001 substeps exceed this server's limit "
            "of 1000 per episode (max_episode_substeps, --max-episode-substeps)");
}

TEST(RequestLimits, TheSumOverARequestIsBounded) {
  RequestLimits l;
  l.max_request_substeps = 3000;
  const std::vector<sim::EpisodeConfig> three(3, Config(200, 5));
  EXPECT_TRUE(CheckRequestWork(three, false, l, "samples", Item).ok());
  std::vector<sim::EpisodeConfig> four = three;
  four.push_back(Config(2, 1));
  const absl::Status s = CheckRequestWork(four, false, l, "samples", Item);
  EXPECT_EQ(s.code(), absl::StatusCode::kResourceExhausted);
  EXPECT_NE(s.message().find("samples: 4 episodes need 3002 substeps"), std::string::npos) << s;
  EXPECT_NE(s.message().find("(max_request_substeps, --max-request-substeps)"), std::string::npos);
}

TEST(RequestLimits, TrajectoryBytesAreEstimatedFromTheCountsOnlyWhenAsked) {
  const uint64_t per_step = TrajectoryBytesPerStep();
  EXPECT_EQ(per_step, 154u);  // 12 doubles + a step of a State, 4 doubles of a GainVector, framing
  RequestLimits l;
  l.max_trajectory_bytes = 2 * 201 * per_step;
  const std::vector<sim::EpisodeConfig> two(2, Config(200, 5));
  EXPECT_TRUE(CheckRequestWork(two, true, l, "count", Item).ok());
  const std::vector<sim::EpisodeConfig> three(3, Config(200, 5));
  EXPECT_TRUE(CheckRequestWork(three, false, l, "count", Item).ok());
  const absl::Status s = CheckRequestWork(three, true, l, "count", Item);
  EXPECT_EQ(s.code(), absl::StatusCode::kResourceExhausted);
  EXPECT_NE(s.message().find("include_trajectories: 3 episodes of 603 recorded states"), std::string::npos) << s;
  EXPECT_NE(s.message().find("(max_trajectory_bytes, --max-trajectory-mb)"), std::string::npos);
}

TEST(RequestLimits, TheEstimateBoundsARealTrajectory) {
  sim::Episode ep;
  ep.Reset(Config(50, 5));
  v1::Trajectory t;
  protocol::FillState(ep.Snapshot(), t.add_states());
  const double gains[4] = {1e300, -1e-300, 3.0, -0.25};
  while (!ep.done()) {
    ep.Step(gains);
    protocol::FillState(ep.Snapshot(), t.add_states());
    auto* g = t.add_gains();
    g->set_k_dc(gains[0]), g->set_k_a(gains[1]), g->set_k_i(gains[2]), g->set_k_g(gains[3]);
  }
  EXPECT_LE(t.ByteSizeLong(), static_cast<size_t>(t.states_size()) * TrajectoryBytesPerStep());
}

}  // namespace
}  // namespace aeropilot::eval
