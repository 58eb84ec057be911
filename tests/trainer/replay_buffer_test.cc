#include <map>

#include <gtest/gtest.h>

#include "trainer/ddpg/replay_buffer.h"

namespace aeropilot::ddpg {
namespace {

void AddNumbered(ReplayBuffer* b, int i) {
  const float obs[2] = {float(i), float(-i)}, critic[3] = {float(i), 0, 1}, action[1] = {float(i) / 10};
  const float next[2] = {float(i + 1), 0}, next_critic[3] = {float(i + 1), 0, 1};
  b->Add(obs, critic, action, -float(i), 1.0f / float(i + 1), next, next_critic, i % 2 == 0);
}

TEST(ReplayBuffer, OverwritesTheOldestWhenFull) {
  ReplayBuffer b(4, 2, 3, 1);
  for (int i = 0; i < 6; ++i) AddNumbered(&b, i);
  EXPECT_EQ(b.size(), 4);
  std::mt19937_64 rng(1);
  Batch batch;
  std::map<int, int> seen;
  b.Sample(4000, rng, &batch);
  for (int j = 0; j < 4000; ++j) {
    const int i = static_cast<int>(batch.obs(0, j));
    ++seen[i];
    // Every field of a sample belongs to the same transition.
    EXPECT_EQ(batch.reward(0, j), -float(i));
    EXPECT_EQ(batch.discount(0, j), 1.0f / float(i + 1));
    EXPECT_EQ(batch.next_obs(0, j), float(i + 1));
    EXPECT_EQ(batch.critic_obs(0, j), float(i));
    EXPECT_FLOAT_EQ(batch.action(0, j), float(i) / 10);
    EXPECT_EQ(batch.done(0, j), i % 2 == 0 ? 1.0f : 0.0f);
  }
  EXPECT_EQ(seen.count(0), 0u);
  EXPECT_EQ(seen.count(1), 0u);
  // Uniform: each of 2..5 about 1000 times (binomial sd ~27).
  for (int i = 2; i < 6; ++i) EXPECT_NEAR(seen[i], 1000, 150) << i;
}

TEST(ReplayBuffer, ArchiveRoundTripKeepsInsertionOrder) {
  ReplayBuffer b(3, 2, 3, 1);
  for (int i = 0; i < 5; ++i) AddNumbered(&b, i);  // holds 2, 3, 4
  nn::TensorArchive archive;
  b.AddTo(&archive);
  const auto rewards = archive.F32("replay/reward", {3, 1}).value();
  EXPECT_EQ(rewards, (std::vector<float>{-2, -3, -4}));
  nn::TensorArchive parsed = nn::TensorArchive::Parse(archive.Serialize()).value();
  ReplayBuffer c(3, 2, 3, 1);
  ASSERT_TRUE(c.ReadFrom(parsed).ok());
  EXPECT_EQ(c.size(), 3);
  AddNumbered(&c, 5);  // must overwrite the oldest (2)
  nn::TensorArchive again;
  c.AddTo(&again);
  EXPECT_EQ(again.F32("replay/reward", {3, 1}).value(), (std::vector<float>{-3, -4, -5}));
  EXPECT_EQ(again.F32("replay/discount", {3, 1}).value(), (std::vector<float>{1.0f / 4, 1.0f / 5, 1.0f / 6}));
}

TEST(ReplayBuffer, RejectsAStateLargerThanTheCapacity) {
  ReplayBuffer b(5, 2, 3, 1);
  for (int i = 0; i < 5; ++i) AddNumbered(&b, i);
  nn::TensorArchive archive;
  b.AddTo(&archive);
  ReplayBuffer small(2, 2, 3, 1);
  EXPECT_NE(small.ReadFrom(archive).message().find("more than the capacity"), absl::string_view::npos);
}

// A state from before transitions carried their own discount does not resume.
TEST(ReplayBuffer, RefusesAStateWithoutDiscounts) {
  nn::TensorArchive archive;
  const std::vector<float> two(2 * 2), three(2 * 3), one(2 * 1);
  for (auto [name, data] : {std::pair{"replay/obs", &two}, {"replay/critic_obs", &three},
                            {"replay/action", &one}, {"replay/reward", &one}, {"replay/next_obs", &two},
                            {"replay/next_critic_obs", &three}, {"replay/done", &one}}) {
    const int64_t cols = static_cast<int64_t>(data->size()) / 2;
    archive.AddF32(name, {2, cols}, data->data());
  }
  ReplayBuffer b(5, 2, 3, 1);
  const absl::Status s = b.ReadFrom(archive);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("replay/discount"), absl::string_view::npos) << s.message();
}

}  // namespace
}  // namespace aeropilot::ddpg
