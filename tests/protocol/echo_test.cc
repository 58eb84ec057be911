// The options in effect that the env and eval services echo: resubmitted,
// they give the same episode bit for bit (drawn starts included), and both
// services name a bad field the same way. The env is its EnvCore (the
// service without the transport), the evaluator its request conversion.
#include <gtest/gtest.h>

#include <cstring>
#include <string>
#include <vector>

#include "server/env/env_core.h"
#include "server/eval/episode_runner.h"
#include "server/eval/gain_policy.h"
#include "server/eval/request_convert.h"
#include "server/protocol/episode_result.h"
#include "tests/env/env_test_util.h"

namespace aeropilot {
namespace {

using env::testing::BitEqual;
using env::testing::ExpectSameResult;

// Every field of a snapshot, doubles bit for bit (no padding compared).
std::string StateBytes(const sim::EpisodeSnapshot& s) {
  v1::State state;
  protocol::FillState(s, &state);
  return state.SerializeAsString();
}

env::EnvServerConfig CoreConfig() {
  env::EnvServerConfig c;
  c.threads = 1;
  return c;
}

v1::EpisodeResult ResetOne(env::EnvCore& core, const v1::EpisodeOptions& options) {
  v1::ResetRequest request;
  *request.add_episodes()->mutable_options() = options;
  v1::ResetResponse response;
  const absl::Status s = core.Reset(request, core.unary_caller(), &response);
  EXPECT_TRUE(s.ok()) << s;
  return response.episodes(0);
}

v1::EpisodeResult StepOne(env::EnvCore& core, uint64_t id, const std::vector<double>& action) {
  v1::StepRequest request;
  auto* item = request.add_steps();
  item->set_episode_id(id);
  for (double a : action) item->add_action(a);
  v1::StepResponse response;
  const absl::Status s = core.Step(request, core.unary_caller(), &response);
  EXPECT_TRUE(s.ok()) << s;
  return response.results(0);
}

// Gains that fly (stabilising) and gains that diverge, and a fin command.
std::vector<double> ActionFor(const v1::EpisodeOptions& o, int k) {
  if (o.action_mode() == v1::ACTION_MODE_FIN) return {0.1 * std::sin(0.05 * k)};
  if (o.seed() % 2) return {3, 0.05, 100, 2};
  return {1.2, 0.01, 5.0, -0.25};
}

TEST(EnvEcho, EchoedOptionsOfADrawnStartReproduceTheEpisode) {
  env::EnvCore core(CoreConfig());
  for (uint64_t seed = 0; seed < 24; ++seed) {
    SCOPED_TRACE(seed);
    v1::EpisodeOptions sent;
    sent.set_seed(seed);
    if (seed % 3 == 1) sent.set_action_mode(v1::ACTION_MODE_FIN);
    if (seed % 4 == 2) {
      sent.set_alpha_limit_deg(10.0 + seed);
      sent.set_reward_floor(-2.5);
      sent.set_diverged_step_reward(-7.0);
    }
    if (seed % 5 == 3) sent.set_max_steps(60);
    const v1::EpisodeResult first = ResetOne(core, sent);
    const v1::EpisodeOptions echoed = first.options();
    // The drawn start is echoed as degrees that convert back exactly.
    EXPECT_TRUE(BitEqual(echoed.alpha0_deg() * sim::kDegToRad, first.state().alpha()));
    v1::EpisodeOptions resubmitted = echoed;
    resubmitted.clear_seed();  // not even the seed is needed: every draw is fixed
    const v1::EpisodeResult second = ResetOne(core, resubmitted);
    ExpectSameResult(first, second);
    bool done = false;
    for (int k = 0; !done; ++k) {
      const auto action = ActionFor(sent, k);
      const v1::EpisodeResult a = StepOne(core, first.episode_id(), action);
      const v1::EpisodeResult b = StepOne(core, second.episode_id(), action);
      ExpectSameResult(a, b);
      done = a.terminated() || a.truncated();
      ASSERT_LT(k, 1000);
    }
  }
}

// The evaluator's echo reproduces its episode, and means the same episode to
// the env (one conversion for both services).
TEST(EvalEcho, EchoedOptionsReproduceTheEpisodeInTheEvaluatorAndTheEnv) {
  const eval::ConstantGainPolicy policy(sim::Gains{1.2, 0.01, 5.0, -0.25});
  env::EnvCore core(CoreConfig());
  v1::EpisodeOptions defaults;
  defaults.set_substeps(7);
  for (uint64_t index = 0; index < 40; ++index) {
    SCOPED_TRACE(index);
    v1::EpisodeOptions scenario;
    if (index % 4 == 1) scenario.set_alpha0_deg(20.0);
    if (index % 4 == 2) scenario.set_alpha_limit_deg(30.0);
    const auto config = eval::ResolveScenario(scenario, &defaults, 99, index, "scenarios[0]");
    ASSERT_TRUE(config.ok()) << config.status();
    const eval::EpisodeRun run = eval::RunEpisode(policy, *config, 1, true);
    v1::EpisodeEvaluation evaluation;
    eval::FillEpisode(*config, run, false, &evaluation);
    const v1::EpisodeOptions& echoed = evaluation.options();
    EXPECT_EQ(echoed.substeps(), 7u);

    const auto again = eval::ResolveScenario(echoed, nullptr, 12345, 777, "scenarios[1]");
    ASSERT_TRUE(again.ok()) << again.status();
    EXPECT_TRUE(BitEqual(again->alpha0_rad, config->alpha0_rad));
    const eval::EpisodeRun rerun = eval::RunEpisode(policy, *again, 1, true);
    EXPECT_TRUE(BitEqual(rerun.metrics.episode_return, run.metrics.episode_return));
    ASSERT_EQ(rerun.states.size(), run.states.size());
    for (size_t k = 0; k < run.states.size(); ++k) {
      ASSERT_EQ(StateBytes(rerun.states[k]), StateBytes(run.states[k])) << "step " << k;
    }

    // The same options to the env: the evaluator's trajectory, state by state.
    const v1::EpisodeResult reset = ResetOne(core, echoed);
    v1::State want;
    protocol::FillState(run.states[0], &want);
    EXPECT_TRUE(BitEqual(reset.state().alpha(), want.alpha()));
    EXPECT_TRUE(BitEqual(reset.state().mach(), want.mach()));
    EXPECT_TRUE(BitEqual(reset.state().h(), want.h()));
    for (size_t k = 0; k + 1 < run.states.size() && k < run.gains.size(); ++k) {
      const auto gains = run.gains[k].ToArray();
      const v1::EpisodeResult r =
          StepOne(core, reset.episode_id(), std::vector<double>(gains.begin(), gains.end()));
      protocol::FillState(run.states[k + 1], &want);
      ASSERT_TRUE(BitEqual(r.state().az(), want.az())) << "step " << k;
      ASSERT_TRUE(BitEqual(r.state().delta_dot(), want.delta_dot())) << "step " << k;
    }
  }
}

// A bad option reads the same from both services after their own prefix.
TEST(BadOptions, EnvAndEvalNameTheFieldAlike) {
  env::EnvCore core(CoreConfig());
  struct Case {
    void (*edit)(v1::EpisodeOptions*);
    const char* why;
  };
  const Case cases[] = {
      {[](v1::EpisodeOptions* o) { o->set_reward(static_cast<v1::RewardVariant>(9)); },
       "reward: 9 is not a RewardVariant (0 unspecified, 1 shaped, 2 unshaped)"},
      {[](v1::EpisodeOptions* o) { o->set_action_mode(static_cast<v1::ActionMode>(5)); },
       "action_mode: 5 is not an ActionMode (0 unspecified, 1 gains, 2 fin)"},
      {[](v1::EpisodeOptions* o) {
         for (int i = 0; i < 4; ++i) o->add_aero_scale(1.0);
       },
       "aero_scale: 4 factors given, expected 0 or 9 (a_a a_n b_n c_n d_n a_m b_m c_m d_m)"},
      {[](v1::EpisodeOptions* o) { o->set_alpha_limit_deg(200); },
       "alpha_limit_deg: 200 is outside [1, 180]"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.why);
    v1::ResetRequest request;
    request.add_episodes();
    c.edit(request.add_episodes()->mutable_options());
    v1::ResetResponse response;
    const absl::Status env_status = core.Reset(request, core.unary_caller(), &response);
    EXPECT_EQ(env_status.code(), absl::StatusCode::kInvalidArgument);
    EXPECT_EQ(env_status.message(), std::string("episodes[1].options.") + c.why);

    v1::EpisodeOptions scenario;
    c.edit(&scenario);
    const auto eval_status = eval::ResolveScenario(scenario, nullptr, 1, 0, "scenarios[2]");
    ASSERT_FALSE(eval_status.ok());
    EXPECT_EQ(eval_status.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_EQ(eval_status.status().message(), std::string("scenarios[2].") + c.why);
  }
  // The evaluator's own rules, in the same form.
  v1::EpisodeOptions fin;
  fin.set_action_mode(v1::ACTION_MODE_FIN);
  EXPECT_EQ(eval::ResolveScenario(fin, nullptr, 1, 0, "defaults").status().message(),
            "defaults.action_mode: the evaluator flies gain policies; only ACTION_MODE_GAINS");
  v1::EpisodeOptions one_step;
  one_step.set_max_steps(1);
  EXPECT_EQ(eval::ResolveScenario(one_step, nullptr, 1, 0, "scenarios[0]").status().message(),
            "scenarios[0].max_steps: the step metrics need at least 2 steps");
}

}  // namespace
}  // namespace aeropilot
