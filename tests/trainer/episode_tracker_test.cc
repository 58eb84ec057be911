// EpisodeTracker: step results -> transitions (one per decision, discounted
// over the held steps) and finished-episode records. No server.
#include <cmath>

#include <gtest/gtest.h>

#include "trainer/episode_tracker.h"

namespace aeropilot::trainer {
namespace {

TrackerOptions Options(int action_repeat, bool bootstrap_on_truncation = true) {
  TrackerOptions o;
  o.normaliser = nn::ObservationNormaliser::Create({0, 0, 0}, {2, 4, 1000}).value();
  o.action_size = 2;
  o.critic_observation_size = 3;
  o.action_repeat = action_repeat;
  o.gamma = 0.5;
  o.bootstrap_on_truncation = bootstrap_on_truncation;
  return o;
}

const std::vector<double> kObs = {1.0, 2.0, 3000.0};

StepView At(double reward, bool terminated = false, bool truncated = false,
            const std::vector<double>& obs = kObs) {
  return {obs, {}, reward, terminated, truncated};
}

TEST(EpisodeTracker, OneTransitionPerDecisionWithTheDiscountedReward) {
  const TrackerOptions o = Options(3);
  EpisodeTracker e(&o);
  e.Start({7, 99, 1, 3, 9000}, std::vector<double>{2.0, 4.0, 1000.0}, {});
  EXPECT_EQ(e.observation(), (std::vector<float>{1.0f, 1.0f, 1.0f}));  // normalised
  ASSERT_TRUE(e.deciding());
  e.Decide(std::vector<float>{0.25f, -0.5f});
  e.Sent(std::vector<double>{1.0, 10.0});
  EXPECT_FALSE(e.Step(At(-1.0)).transition);
  EXPECT_FALSE(e.deciding());  // holding the decision
  e.Sent(std::vector<double>{1.0, 10.0});
  EXPECT_FALSE(e.Step(At(-2.0)).transition);
  e.Sent(std::vector<double>{1.0, 10.0});
  const StepOutcome out = e.Step(At(-4.0, false, false, {4.0, 8.0, 500.0}));
  ASSERT_TRUE(out.transition);
  EXPECT_FALSE(out.finished);
  const Transition& t = *out.transition;
  EXPECT_FLOAT_EQ(t.reward, -1.0f + 0.5f * -2.0f + 0.25f * -4.0f);
  EXPECT_EQ(std::vector<float>(t.observation.begin(), t.observation.end()), (std::vector<float>{1, 1, 1}));
  EXPECT_EQ(std::vector<float>(t.action.begin(), t.action.end()), (std::vector<float>{0.25f, -0.5f}));
  EXPECT_EQ(std::vector<float>(t.next_observation.begin(), t.next_observation.end()),
            (std::vector<float>{2.0f, 2.0f, 0.5f}));
  // The critic sees the normalised observation unless full_state_critic.
  EXPECT_EQ(std::vector<float>(t.critic_observation.begin(), t.critic_observation.end()),
            (std::vector<float>{1, 1, 1}));
  EXPECT_FALSE(t.done);
  EXPECT_TRUE(e.deciding());
}

TEST(EpisodeTracker, TheServersTerminationEndsTheEpisodeAsDivergedWithoutBootstrap) {
  const TrackerOptions o = Options(10);
  EpisodeTracker e(&o);
  e.Start({3, 5, -10, 2.5, 7000}, kObs, {});
  e.Decide(std::vector<float>{0, 0});
  e.Sent(std::vector<double>{2.0, 4.0});
  e.Step(At(-1.0));
  e.Sent(std::vector<double>{4.0, 8.0});
  // The server's reward is taken as is (the floor and the penalty are the sim's).
  const StepOutcome out = e.Step(At(-1990.0, /*terminated=*/true, false, {NAN, 1.0, 1.0}));
  ASSERT_TRUE(out.transition);  // the decision ends early
  EXPECT_TRUE(out.transition->done);
  EXPECT_FLOAT_EQ(out.transition->reward, -1.0f + 0.5f * -1990.0f);
  EXPECT_EQ(out.transition->next_observation[0], 0.0f);  // non-finite kept finite
  ASSERT_TRUE(out.finished);
  const FinishedEpisode& f = *out.finished;
  EXPECT_TRUE(f.diverged);
  EXPECT_EQ(f.steps, 2);
  EXPECT_DOUBLE_EQ(f.ret, -1991.0);
  EXPECT_EQ(f.start.index, 3);
  EXPECT_EQ(f.start.seed, 5u);
  EXPECT_EQ(f.mean_action, (std::vector<double>{3.0, 6.0}));
}

TEST(EpisodeTracker, TruncationBootstrapsOnlyIfConfigured) {
  for (bool bootstrap : {true, false}) {
    const TrackerOptions o = Options(2, bootstrap);
    EpisodeTracker e(&o);
    e.Start({}, kObs, {});
    e.Decide(std::vector<float>{0, 0});
    e.Step(At(-1.0));
    const StepOutcome out = e.Step(At(-1.0, false, /*truncated=*/true));
    ASSERT_TRUE(out.transition && out.finished);
    EXPECT_EQ(out.transition->done, !bootstrap);
    EXPECT_FALSE(out.finished->diverged);
  }
}

TEST(EpisodeTracker, FullStateCriticAndRestartClearTheEpisode) {
  TrackerOptions o = Options(1);
  o.full_state_critic = true;
  o.critic_observation_size = 2;
  EpisodeTracker e(&o);
  const std::vector<float> features = {0.5f, -0.5f}, later = {0.25f, 0.75f};
  e.Start({}, kObs, features);
  e.Decide(std::vector<float>{1, 1});
  e.Sent(std::vector<double>{5.0, 5.0});
  StepOutcome out = e.Step({kObs, later, -3.0, false, false});
  ASSERT_TRUE(out.transition);
  EXPECT_EQ(std::vector<float>(out.transition->critic_observation.begin(), out.transition->critic_observation.end()),
            features);
  EXPECT_EQ(std::vector<float>(out.transition->next_critic_observation.begin(),
                               out.transition->next_critic_observation.end()),
            later);
  // A new episode in the same slot starts from nothing.
  e.Start({1, 2, 0, 3, 8000}, kObs, features);
  e.Decide(std::vector<float>{0, 0});
  e.Sent(std::vector<double>{1.0, 1.0});
  out = e.Step({kObs, later, -0.5, false, true});
  ASSERT_TRUE(out.finished);
  EXPECT_DOUBLE_EQ(out.finished->ret, -0.5);
  EXPECT_EQ(out.finished->steps, 1);
  EXPECT_EQ(out.finished->mean_action, (std::vector<double>{1.0, 1.0}));
}

}  // namespace
}  // namespace aeropilot::trainer
