#include <gtest/gtest.h>

#include "trainer/ddpg/sum_tree.h"

namespace aeropilot::ddpg {
namespace {

// Five leaves (the tree rounds up to eight): 1, 2, 3, 4, 0.
SumTree Example() {
  SumTree t(5);
  for (int i = 0; i < 4; ++i) t.Set(i, i + 1.0);
  return t;
}

TEST(SumTree, TotalFollowsEverySet) {
  SumTree t = Example();
  EXPECT_EQ(t.Total(), 10.0);
  t.Set(2, 0.5);  // 1, 2, 0.5, 4, 0
  EXPECT_EQ(t.Total(), 7.5);
  EXPECT_EQ(t.Get(2), 0.5);
  t.Set(4, 2.5);
  EXPECT_EQ(t.Total(), 10.0);
  t.Set(0, 0.0);
  EXPECT_EQ(t.Total(), 9.0);
}

TEST(SumTree, FindReturnsTheLeafWhosePrefixIntervalHoldsTheMass) {
  const SumTree t = Example();  // intervals [0,1) [1,3) [3,6) [6,10)
  const std::pair<double, int64_t> cases[] = {{0.0, 0}, {0.999, 0}, {1.0, 1}, {2.999, 1}, {3.0, 2},
                                              {5.999, 2}, {6.0, 3}, {9.999, 3}};
  for (auto [mass, leaf] : cases) EXPECT_EQ(t.Find(mass), leaf) << mass;
}

TEST(SumTree, FindNeverReturnsAnEmptyLeaf) {
  const SumTree t = Example();
  // At or past the total (rounding): the last leaf with mass, not the empty leaf 4.
  EXPECT_EQ(t.Find(10.0), 3);
  EXPECT_EQ(t.Find(1e9), 3);
  SumTree gap(3);  // 1, 0, 2: the empty middle leaf is skipped
  gap.Set(0, 1.0);
  gap.Set(2, 2.0);
  EXPECT_EQ(gap.Find(0.999), 0);
  EXPECT_EQ(gap.Find(1.0), 2);
  EXPECT_EQ(gap.Find(2.999), 2);
}

TEST(SumTree, OneLeaf) {
  SumTree t(1);
  t.Set(0, 0.25);
  EXPECT_EQ(t.Total(), 0.25);
  EXPECT_EQ(t.Find(0.1), 0);
  EXPECT_EQ(t.Find(0.3), 0);
}

}  // namespace
}  // namespace aeropilot::ddpg
