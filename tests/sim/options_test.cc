#include "server/sim/options.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>

#include "server/sim/action_space.h"

namespace aeropilot::sim {
namespace {

std::string Message(const EpisodeRequest& r) {
  return std::string(ValidateEpisodeRequest(r).message());
}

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
  EXPECT_TRUE(ValidateEpisodeRequest(r).ok());
  r.substeps = 0;
  EXPECT_EQ(ValidateEpisodeRequest(r).message(), "substeps: 0 is outside [1, 1000]");
  EXPECT_EQ(ValidateEpisodeRequest(r).code(), absl::StatusCode::kInvalidArgument);
  r = {};
  r.mach0 = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(Message(r).rfind("mach0: must be finite", 0), 0u) << Message(r);
  r = {};
  r.alpha0_deg = 25.0;
  EXPECT_EQ(Message(r).rfind("alpha0_deg:", 0), 0u) << Message(r);
  r = {};
  r.alpha_limit_deg = 0.0;
  EXPECT_EQ(Message(r).rfind("alpha_limit_deg:", 0), 0u) << Message(r);
  r = {};
  r.reward_floor = 1.0;
  EXPECT_EQ(Message(r).rfind("reward_floor:", 0), 0u) << Message(r);
  r = {};
  r.diverged_step_reward = std::numeric_limits<double>::infinity();
  EXPECT_EQ(Message(r).rfind("diverged_step_reward: must be finite", 0), 0u) << Message(r);
  r = {};
  r.h0_m = 20000.0;
  EXPECT_EQ(Message(r).rfind("h0_m:", 0), 0u) << Message(r);
  r = {};
  r.aero_scale = kUnitAeroScale;
  (*r.aero_scale)[3] = -1.0;
  EXPECT_EQ(Message(r).rfind("aero_scale[3] (c_n):", 0), 0u) << Message(r);
  r = {};
  r.max_steps = -5;
  EXPECT_EQ(Message(r).rfind("max_steps:", 0), 0u) << Message(r);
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

// The divergence options' defaults are SPEC's rule: no alpha limit, no
// reward floor (+-inf, "none"), -10 per remaining step of a diverged episode.
TEST(OptionsTest, DivergenceDefaultsAreSpecsRule) {
  const OptionDef& limit = *FindOptionDef("alpha_limit_deg");
  const OptionDef& floor = *FindOptionDef("reward_floor");
  const OptionDef& charge = *FindOptionDef("diverged_step_reward");
  EXPECT_EQ(limit.default_value, std::numeric_limits<double>::infinity());
  EXPECT_EQ(floor.default_value, -std::numeric_limits<double>::infinity());
  EXPECT_EQ(charge.default_value, -10.0);
  const EpisodeConfig c = ResolveEpisodeConfig(EpisodeRequest{}, 1);
  EXPECT_EQ(c.alpha_limit_rad, std::numeric_limits<double>::infinity());
  EXPECT_EQ(c.reward_floor, -std::numeric_limits<double>::infinity());
  EXPECT_EQ(c.diverged_step_reward, -10.0);
  // The table's order is EpisodeOptions' field order (11, 12, 13 last).
  const auto defs = EpisodeOptionDefs();
  ASSERT_EQ(defs.size(), 13u);
  EXPECT_STREQ(defs[10].name, "alpha_limit_deg");
  EXPECT_STREQ(defs[11].name, "reward_floor");
  EXPECT_STREQ(defs[12].name, "diverged_step_reward");
  // The bounds: a limit of 1 to 180 deg, floor and charge in [-1e6, 0].
  EpisodeRequest r;
  r.alpha_limit_deg = 180.0;
  r.reward_floor = -1e6;
  r.diverged_step_reward = 0.0;
  EXPECT_TRUE(ValidateEpisodeRequest(r).ok());
  r.alpha_limit_deg = 180.5;
  EXPECT_EQ(Message(r), "alpha_limit_deg: 180.5 is outside [1, 180]");
  r = {};
  r.reward_floor = -std::numeric_limits<double>::infinity();
  EXPECT_EQ(Message(r), "reward_floor: must be finite, got -inf");
  r = {};
  r.diverged_step_reward = 0.5;
  EXPECT_EQ(Message(r), "diverged_step_reward: 0.5 is outside [-1000000, 0]");
}

// The limit converts as the trainer's rule did: deg * pi / 180.
TEST(OptionsTest, AlphaLimitConvertsAsTheTrainerDid) {
  EpisodeRequest r;
  r.alpha_limit_deg = 60.0;
  r.reward_floor = -10.0;
  r.diverged_step_reward = -10.0;
  const EpisodeConfig c = ResolveEpisodeConfig(r, 0);
  EXPECT_EQ(c.alpha_limit_rad, 60.0 * 3.141592653589793 / 180.0);
  EXPECT_EQ(c.reward_floor, -10.0);
  EXPECT_EQ(c.diverged_step_reward, -10.0);
}

// ResolvedRequest is the inverse of ResolveEpisodeConfig: every option set,
// valid, and resolving (under any fresh seed) to the same config bit for bit.
TEST(OptionsTest, ResolvedRequestReproducesTheConfig) {
  const auto same = [](const EpisodeConfig& a, const EpisodeConfig& b) {
    return std::memcmp(&a.alpha0_rad, &b.alpha0_rad, sizeof(double)) == 0 &&
           a.seed == b.seed && a.mach0 == b.mach0 && a.h0_m == b.h0_m &&
           a.command_mps2 == b.command_mps2 && a.reward == b.reward &&
           a.action_mode == b.action_mode && a.substeps == b.substeps &&
           a.aero_scale == b.aero_scale && a.max_steps == b.max_steps &&
           std::memcmp(&a.alpha_limit_rad, &b.alpha_limit_rad, sizeof(double)) == 0 &&
           a.reward_floor == b.reward_floor && a.diverged_step_reward == b.diverged_step_reward;
  };
  for (uint64_t seed = 0; seed < 2000; ++seed) {
    EpisodeRequest r;
    r.seed = seed;
    if (seed % 3 == 1) r.alpha_limit_deg = 1.0 + static_cast<double>(seed % 179) * 0.37;
    if (seed % 5 == 2) r.reward_floor = -0.1 * static_cast<double>(seed);
    if (seed % 7 == 3) r.alpha0_deg = (seed % 2 ? 20.0 : -20.0);
    const EpisodeConfig c = ResolveEpisodeConfig(r, 0);
    const EpisodeRequest echoed = ResolvedRequest(c);
    ASSERT_TRUE(ValidateEpisodeRequest(echoed).ok()) << seed << " " << ValidateEpisodeRequest(echoed);
    ASSERT_TRUE(echoed.seed && echoed.alpha0_deg && echoed.mach0 && echoed.h0_m &&
                echoed.command_mps2 && echoed.reward && echoed.action_mode && echoed.substeps &&
                echoed.aero_scale && echoed.max_steps && echoed.diverged_step_reward);
    EXPECT_EQ(echoed.alpha_limit_deg.has_value(), r.alpha_limit_deg.has_value()) << seed;
    EXPECT_EQ(echoed.reward_floor.has_value(), r.reward_floor.has_value()) << seed;
    EXPECT_TRUE(same(ResolveEpisodeConfig(echoed, seed + 1), c)) << seed;
  }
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
  EXPECT_TRUE(ValidateAction(ActionMode::kGains, good).ok());
  const absl::Status short_action = ValidateAction(ActionMode::kGains, std::span(good, 3));
  EXPECT_EQ(short_action.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(short_action.message(), "action: expected 4 values (K_DC, K_A, K_I, K_g), got 3");
  const double bad[4] = {1.2, std::numeric_limits<double>::infinity(), 5, -0.25};
  EXPECT_EQ(ValidateAction(ActionMode::kGains, bad).message(),
            "action[1] (K_A): must be finite, got inf");
  EXPECT_TRUE(ValidateAction(ActionMode::kFin, std::span(good, 1)).ok());
  EXPECT_EQ(ValidateAction(ActionMode::kFin, good).message(),
            "action: expected 1 values (delta_c), got 4");
  EXPECT_EQ(ActionSpace(ActionMode::kGains)[2].high, 100.0);
  EXPECT_NEAR(ActionSpace(ActionMode::kFin)[0].high, 30.0 * kDegToRad, 1e-15);
  EXPECT_EQ(ObservationSpace(ActionMode::kFin).size(), 6u);
}

}  // namespace
}  // namespace aeropilot::sim
