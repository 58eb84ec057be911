// LimitNamedBy: the label a RESOURCE_EXHAUSTED message gives the limit
// counter. The name before the first ':' as the project's errors put it,
// list indexes dropped; anything else is "unnamed" so that no message can
// grow the label set.
#include "metrics/limit_name.h"

#include <string>

#include <gtest/gtest.h>

namespace aeropilot::metrics {
namespace {

TEST(LimitNamedBy, TheFieldOrLimitBeforeTheColon) {
  EXPECT_EQ(LimitNamedBy("steps: 5000 items exceed the batch limit of 4096"), "steps");
  EXPECT_EQ(LimitNamedBy("count: 9 episodes exceed this server's limit of 4"), "count");
  EXPECT_EQ(LimitNamedBy("max-sessions: 64 streams open"), "max-sessions");
  EXPECT_EQ(LimitNamedBy("include_trajectories: at most 8"), "include_trajectories");
}

TEST(LimitNamedBy, ListIndexesAreDroppedSoOneLimitIsOneLabel) {
  EXPECT_EQ(LimitNamedBy("resets[3].options: too many"), "resets.options");
  EXPECT_EQ(LimitNamedBy("resets[12].options: too many"), "resets.options");
}

TEST(LimitNamedBy, AnythingElseIsUnnamed) {
  EXPECT_EQ(LimitNamedBy(""), "unnamed");
  EXPECT_EQ(LimitNamedBy("no colon at all"), "unnamed");
  EXPECT_EQ(LimitNamedBy(": empty name"), "unnamed");
  EXPECT_EQ(LimitNamedBy("two words: x"), "unnamed");
  EXPECT_EQ(LimitNamedBy("quote\": x"), "unnamed");
  EXPECT_EQ(LimitNamedBy("open[1: x"), "unnamed");
  EXPECT_EQ(LimitNamedBy("close]: x"), "unnamed");
  EXPECT_EQ(LimitNamedBy("[3]: x"), "unnamed");
  EXPECT_EQ(LimitNamedBy(std::string(65, 'a') + ": x"), "unnamed");
  EXPECT_EQ(LimitNamedBy(std::string(64, 'a') + ": x"), std::string(64, 'a'));
}

}  // namespace
}  // namespace aeropilot::metrics
