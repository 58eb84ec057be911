// EpisodeTracker: step results -> transitions (spanning n_step decisions,
// discounted over the held steps) and finished-episode records. No server.
#include <cmath>

#include <gtest/gtest.h>

#include "trainer/episode_tracker.h"

namespace aeropilot::trainer {
namespace {

TrackerOptions Options(int action_repeat, bool bootstrap_on_truncation = true, int n_step = 1) {
  TrackerOptions o;
  o.n_step = n_step;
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
  EXPECT_TRUE(e.Step(At(-1.0)).transitions.empty());
  EXPECT_FALSE(e.deciding());  // holding the decision
  e.Sent(std::vector<double>{1.0, 10.0});
  EXPECT_TRUE(e.Step(At(-2.0)).transitions.empty());
  e.Sent(std::vector<double>{1.0, 10.0});
  const StepOutcome out = e.Step(At(-4.0, false, false, {4.0, 8.0, 500.0}));
  ASSERT_EQ(out.transitions.size(), 1u);
  EXPECT_FALSE(out.finished);
  const Transition& t = out.transitions[0];
  EXPECT_FLOAT_EQ(t.reward, -1.0f + 0.5f * -2.0f + 0.25f * -4.0f);
  EXPECT_EQ(t.discount, 0.125f);  // gamma^3: the decision's three steps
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
  ASSERT_EQ(out.transitions.size(), 1u);  // the decision ends early
  EXPECT_TRUE(out.transitions[0].done);
  EXPECT_FLOAT_EQ(out.transitions[0].reward, -1.0f + 0.5f * -1990.0f);
  EXPECT_EQ(out.transitions[0].next_observation[0], 0.0f);  // non-finite kept finite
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
    ASSERT_TRUE(out.transitions.size() == 1 && out.finished);
    EXPECT_EQ(out.transitions[0].done, !bootstrap);
    EXPECT_EQ(out.transitions[0].discount, 0.25f);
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
  ASSERT_EQ(out.transitions.size(), 1u);
  EXPECT_EQ(std::vector<float>(out.transitions[0].critic_observation.begin(),
                               out.transitions[0].critic_observation.end()),
            features);
  EXPECT_EQ(std::vector<float>(out.transitions[0].next_critic_observation.begin(),
                               out.transitions[0].next_critic_observation.end()),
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

// n-step returns over decisions. The targets below are worked by hand with
// gamma = 0.5 per control step; observation k is {2k, 4k, 1000k}, which the
// normaliser makes {k, k, k}.
std::vector<double> ObsAt(int k) { return {2.0 * k, 4.0 * k, 1000.0 * k}; }
std::vector<float> Vec(std::span<const float> s) { return {s.begin(), s.end()}; }
std::vector<float> Normalised(int k) { return {float(k), float(k), float(k)}; }

// One control step of the episode, deciding `u` first when the tracker asks.
StepOutcome Fly(EpisodeTracker* e, float u, double reward, int obs_after, bool terminated = false,
                bool truncated = false) {
  if (e->deciding()) e->Decide(std::vector<float>{u, -u});
  e->Sent(std::vector<double>{0.0, 0.0});
  return e->Step(At(reward, terminated, truncated, ObsAt(obs_after)));
}

TEST(EpisodeTrackerNStep, MidEpisodeTransitionsSpanNDecisions) {
  const TrackerOptions o = Options(/*action_repeat=*/2, true, /*n_step=*/2);
  EpisodeTracker e(&o);
  e.Start({}, ObsAt(0), {});
  // Decision 1 (u 0.1, from obs 0): rewards -1, -2, R1 = -1 + 0.5 (-2) = -2.
  EXPECT_TRUE(Fly(&e, 0.1f, -1.0, 1).transitions.empty());
  EXPECT_TRUE(Fly(&e, 0.1f, -2.0, 2).transitions.empty());  // the window is not full yet
  // Decision 2 (u 0.2, from obs 2): rewards -4, -8, R2 = -8.
  EXPECT_TRUE(Fly(&e, 0.2f, -4.0, 3).transitions.empty());
  StepOutcome out = Fly(&e, 0.2f, -8.0, 4);
  ASSERT_EQ(out.transitions.size(), 1u);
  const Transition& t1 = out.transitions[0];
  EXPECT_EQ(t1.reward, -4.0f);        // R1 + 0.5^2 R2 = -2 - 2
  EXPECT_EQ(t1.discount, 0.0625f);    // 0.5^4: two decisions of two steps
  EXPECT_FALSE(t1.done);
  EXPECT_EQ(Vec(t1.observation), Normalised(0));
  EXPECT_EQ(Vec(t1.action), (std::vector<float>{0.1f, -0.1f}));
  EXPECT_EQ(Vec(t1.next_observation), Normalised(4));
  // Decision 3 (u 0.3): rewards -16, -32, R3 = -32; decision 2's transition.
  EXPECT_TRUE(Fly(&e, 0.3f, -16.0, 5).transitions.empty());
  out = Fly(&e, 0.3f, -32.0, 6);
  ASSERT_EQ(out.transitions.size(), 1u);
  const Transition& t2 = out.transitions[0];
  EXPECT_EQ(t2.reward, -16.0f);  // R2 + 0.25 R3 = -8 - 8
  EXPECT_EQ(t2.discount, 0.0625f);
  EXPECT_EQ(Vec(t2.observation), Normalised(2));
  EXPECT_EQ(Vec(t2.action), (std::vector<float>{0.2f, -0.2f}));
  EXPECT_EQ(Vec(t2.next_observation), Normalised(6));
  EXPECT_FALSE(out.finished);
}

TEST(EpisodeTrackerNStep, TerminationEndsEveryHeldTransitionWithoutBootstrap) {
  const TrackerOptions o = Options(2, /*bootstrap_on_truncation=*/true, 3);
  EpisodeTracker e(&o);
  e.Start({}, ObsAt(0), {});
  Fly(&e, 0.1f, -1.0, 1);
  Fly(&e, 0.1f, -2.0, 2);  // R1 = -2
  // Decision 2 diverges at its first step: R2 = -100 over one step.
  const StepOutcome out = Fly(&e, 0.2f, -100.0, 3, /*terminated=*/true);
  ASSERT_TRUE(out.finished);
  EXPECT_TRUE(out.finished->diverged);
  ASSERT_EQ(out.transitions.size(), 2u);  // oldest first
  EXPECT_EQ(out.transitions[0].reward, -27.0f);  // R1 + 0.25 R2
  EXPECT_EQ(out.transitions[0].discount, 0.125f);  // three steps spanned (never used: done)
  EXPECT_EQ(Vec(out.transitions[0].observation), Normalised(0));
  EXPECT_EQ(out.transitions[1].reward, -100.0f);
  EXPECT_EQ(out.transitions[1].discount, 0.5f);
  EXPECT_EQ(Vec(out.transitions[1].observation), Normalised(2));
  for (const Transition& t : out.transitions) {
    EXPECT_TRUE(t.done);
    EXPECT_EQ(Vec(t.next_observation), Normalised(3));
  }
}

TEST(EpisodeTrackerNStep, TruncationBootstrapsEachHeldTransitionOverTheStepsItSpans) {
  for (bool bootstrap : {true, false}) {
    SCOPED_TRACE(bootstrap);
    const TrackerOptions o = Options(1, bootstrap, 3);
    EpisodeTracker e(&o);
    e.Start({}, ObsAt(0), {});
    EXPECT_TRUE(Fly(&e, 0.1f, -1.0, 1).transitions.empty());
    EXPECT_TRUE(Fly(&e, 0.2f, -2.0, 2).transitions.empty());
    StepOutcome out = Fly(&e, 0.3f, -4.0, 3);
    ASSERT_EQ(out.transitions.size(), 1u);
    EXPECT_EQ(out.transitions[0].reward, -3.0f);  // -1 + 0.5 (-2) + 0.25 (-4)
    EXPECT_EQ(out.transitions[0].discount, 0.125f);
    EXPECT_FALSE(out.transitions[0].done);  // mid-episode: always bootstraps
    out = Fly(&e, 0.4f, -8.0, 4, false, /*truncated=*/true);
    ASSERT_TRUE(out.finished);
    ASSERT_EQ(out.transitions.size(), 3u);
    const float rewards[3] = {-6.0f, -8.0f, -8.0f};  // -2 + 0.5 (-4) + 0.25 (-8); -4 + 0.5 (-8); -8
    const float discounts[3] = {0.125f, 0.25f, 0.5f};
    for (int k = 0; k < 3; ++k) {
      EXPECT_EQ(out.transitions[k].reward, rewards[k]) << k;
      EXPECT_EQ(out.transitions[k].discount, discounts[k]) << k;
      EXPECT_EQ(out.transitions[k].done, !bootstrap) << k;
      EXPECT_EQ(Vec(out.transitions[k].observation), Normalised(k + 1)) << k;
      EXPECT_EQ(out.transitions[k].action[0], 0.1f * float(k + 2)) << k;
      EXPECT_EQ(Vec(out.transitions[k].next_observation), Normalised(4)) << k;
    }
  }
}

TEST(EpisodeTrackerNStep, AWindowLongerThanTheEpisodeEmitsEverythingAtItsEnd) {
  const TrackerOptions o = Options(2, true, 10);
  EpisodeTracker e(&o);
  e.Start({}, ObsAt(0), {});
  for (int step = 1; step <= 5; ++step) EXPECT_TRUE(Fly(&e, 0.1f * step, -1.0, step).transitions.empty());
  const StepOutcome out = Fly(&e, 0.6f, -1.0, 6, false, true);
  // Three decisions of R = -1 + 0.5 (-1) = -1.5 each.
  ASSERT_EQ(out.transitions.size(), 3u);
  EXPECT_EQ(out.transitions[0].reward, -1.96875f);  // -1.5 (1 + 0.25 + 0.0625)
  EXPECT_EQ(out.transitions[0].discount, 0.015625f);  // 0.5^6
  EXPECT_EQ(out.transitions[1].reward, -1.875f);
  EXPECT_EQ(out.transitions[1].discount, 0.0625f);
  EXPECT_EQ(out.transitions[2].reward, -1.5f);
  EXPECT_EQ(out.transitions[2].discount, 0.25f);
  for (const Transition& t : out.transitions) EXPECT_FALSE(t.done);
  // The next episode in the slot starts with an empty window.
  e.Start({}, ObsAt(0), {});
  Fly(&e, 0.1f, -1.0, 1);
  const StepOutcome next = Fly(&e, 0.1f, -3.0, 2, false, true);
  ASSERT_EQ(next.transitions.size(), 1u);
  EXPECT_EQ(next.transitions[0].reward, -2.5f);
  EXPECT_EQ(Vec(next.transitions[0].observation), Normalised(0));
}

}  // namespace
}  // namespace aeropilot::trainer
