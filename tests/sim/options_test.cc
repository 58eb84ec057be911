#include "server/sim/options.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "server/sim/action_space.h"

namespace aeropilot::sim {
namespace {

TEST(OptionsTest, EveryOptionHasADefinitionWithOrderedBounds) {
  for (const char* name : {"seed", "alpha0_deg", "mach0", "h0_m", "command_mps2", "reward",
                           "action_mode", "substeps", "aero_scale", "max_steps",
                           "alpha_limit_deg", "reward_floor", "diverged_step_reward"}) {
    const OptionDef* d = FindOptionDef(name);
    ASSERT_NE(d, nullptr) << name;
    EXPECT_LE(d->min, d->max) << name;
  }
  EXPECT_EQ(FindOptionDef("nope"), nullptr);
}

TEST(OptionsTest, RejectsOutOfRangeAndNonFiniteNamingTheField) {
  EpisodeRequest r;
  EXPECT_EQ(ValidateEpisodeRequest(r), "");
  r.substeps = 0;
  EXPECT_NE(ValidateEpisodeRequest(r).find("substeps"), std::string::npos);
  r = {};
  r.mach0 = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(ValidateEpisodeRequest(r).rfind("mach0: must be finite", 0), 0u);
  r = {};
  r.alpha0_deg = 25.0;
  EXPECT_EQ(ValidateEpisodeRequest(r).rfind("alpha0_deg:", 0), 0u);
  r = {};
  r.alpha_limit_deg = 0.0;
  EXPECT_EQ(ValidateEpisodeRequest(r).rfind("alpha_limit_deg:", 0), 0u);
  r = {};
  r.reward_floor = 1.0;
  EXPECT_EQ(ValidateEpisodeRequest(r).rfind("reward_floor:", 0), 0u);
  r = {};
  r.diverged_step_reward = std::numeric_limits<double>::infinity();
  EXPECT_EQ(ValidateEpisodeRequest(r).rfind("diverged_step_reward: must be finite", 0), 0u);
  r = {};
  r.h0_m = 20000.0;
  EXPECT_EQ(ValidateEpisodeRequest(r).rfind("h0_m:", 0), 0u);
  r = {};
  r.aero_scale = kUnitAeroScale;
  (*r.aero_scale)[3] = -1.0;
  EXPECT_EQ(ValidateEpisodeRequest(r).rfind("aero_scale[3] (c_n):", 0), 0u);
  r = {};
  r.max_steps = -5;
  EXPECT_EQ(ValidateEpisodeRequest(r).rfind("max_steps:", 0), 0u);
}

TEST(OptionsTest, SameSeedSameDrawsAndFixingOneKeepsTheOthers) {
  EpisodeRequest r;
  r.seed = 42;
  const EpisodeConfig a = ResolveEpisodeConfig(r, 7);
  const EpisodeConfig b = ResolveEpisodeConfig(r, 8);
  EXPECT_EQ(a.seed, 42u);
  EXPECT_EQ(a.alpha0_rad, b.alpha0_rad);
  EXPECT_EQ(a.mach0, b.mach0);
  EXPECT_EQ(a.h0_m, b.h0_m);
  r.mach0 = 3.3;
  const EpisodeConfig c = ResolveEpisodeConfig(r, 9);
  EXPECT_EQ(c.mach0, 3.3);
  EXPECT_EQ(c.alpha0_rad, a.alpha0_rad);
  EXPECT_EQ(c.h0_m, a.h0_m);
  // Unset seed: the fresh one is used.
  EXPECT_EQ(ResolveEpisodeConfig(EpisodeRequest{}, 99).seed, 99u);
}

TEST(OptionsTest, DrawsCoverTheEnvelopeUniformly) {
  double sum_alpha = 0, sum_mach = 0, sum_h = 0;
  double min_alpha = 1e9, max_alpha = -1e9;
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    EpisodeRequest r;
    r.seed = i;
    const EpisodeConfig c = ResolveEpisodeConfig(r, 0);
    ASSERT_GE(c.mach0, 2.0);
    ASSERT_LT(c.mach0, 4.0);
    ASSERT_GE(c.h0_m, 6000.0);
    ASSERT_LT(c.h0_m, 14000.0);
    sum_alpha += c.alpha0_rad;
    sum_mach += c.mach0;
    sum_h += c.h0_m;
    min_alpha = std::min(min_alpha, c.alpha0_rad);
    max_alpha = std::max(max_alpha, c.alpha0_rad);
  }
  // Means of U[a, b] within ~5 standard errors.
  EXPECT_NEAR(sum_alpha / n, 0.0, 5 * 0.2015 / std::sqrt(n));
  EXPECT_NEAR(sum_mach / n, 3.0, 5 * 0.5774 / std::sqrt(n));
  EXPECT_NEAR(sum_h / n, 10000.0, 5 * 2309.4 / std::sqrt(n));
  EXPECT_NEAR(max_alpha, 20.0 * kDegToRad, 0.01);
  EXPECT_NEAR(min_alpha, -20.0 * kDegToRad, 0.01);
}

TEST(ActionSpaceTest, ValidatesLengthAndFiniteness) {
  const double good[4] = {1.2, 0.01, 5, -0.25};
  EXPECT_EQ(ValidateAction(ActionMode::kGains, good, "a"), "");
  EXPECT_EQ(ValidateAction(ActionMode::kGains, std::span(good, 3), "steps[0].action")
                .rfind("steps[0].action: expected 4 values", 0),
            0u);
  const double bad[4] = {1.2, std::numeric_limits<double>::infinity(), 5, -0.25};
  EXPECT_EQ(ValidateAction(ActionMode::kGains, bad, "x").rfind("x[1] (K_A): must be finite", 0),
            0u);
  EXPECT_EQ(ValidateAction(ActionMode::kFin, std::span(good, 1), "f"), "");
  EXPECT_NE(ValidateAction(ActionMode::kFin, good, "f"), "");
  EXPECT_EQ(ActionSpace(ActionMode::kGains)[2].high, 100.0);
  EXPECT_NEAR(ActionSpace(ActionMode::kFin)[0].high, 30.0 * kDegToRad, 1e-15);
  EXPECT_EQ(ObservationSpace(ActionMode::kFin).size(), 6u);
}

}  // namespace
}  // namespace aeropilot::sim
