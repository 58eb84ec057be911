#include "server/sim/options.h"

#include <cmath>
#include <limits>
#include <sstream>

#include "server/sim/constants.h"
#include "util/splitmix64.h"

namespace aeropilot::sim {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Bounds of a single aero_scale factor: +-40 % robustness studies need
// [0.6, 1.4]; zero and larger factors stay available for what-if studies.
constexpr double kAeroScaleMin = 0.0, kAeroScaleMax = 5.0;

constexpr OptionDef kDefs[] = {
    {"seed", "-", "seed of the drawn initial conditions; unset: a fresh seed", kNaN, 0,
     18446744073709551615.0},
    {"alpha0_deg", "deg", "initial angle of attack; unset: U[-20, 20]", kNaN, -kAlpha0MaxDeg,
     kAlpha0MaxDeg},
    {"mach0", "-", "initial Mach number; unset: U[2, 4]", kNaN, kMach0Min, kMach0Max},
    {"h0_m", "m", "initial height; unset: U[6000, 14000]", kNaN, kH0Min, kH0Max},
    {"command_mps2", "m/s^2", "step command a_zc", kDefaultCommand, -500.0, 500.0},
    {"reward", "enum", "1 shaped (against the reference model), 2 unshaped (against a_zc)", 1,
     1, 2},
    {"action_mode", "enum", "1 gains (K_DC, K_A, K_I, K_g), 2 fin (delta_c)", 1, 1, 2},
    {"substeps", "-", "RK4 substeps per 0.01 s control step", kDefaultSubsteps, 1, 1000},
    {"aero_scale", "-", "9 factors on a_a a_n b_n c_n d_n a_m b_m c_m d_m (each bound)", 1.0,
     kAeroScaleMin, kAeroScaleMax},
    {"max_steps", "steps", "truncation length", kEpisodeSteps, 1, 100000},
    {"alpha_limit_deg", "deg",
     "|alpha| beyond this terminates the episode as diverged; unset: no limit (SPEC: only a "
     "non-finite state ends an episode early)",
     kInfinity, 1.0, 180.0},
    {"reward_floor", "-", "each step's reward is at least this; unset: no floor", -kInfinity,
     -1e6, 0.0},
    {"diverged_step_reward", "-",
     "reward of a diverged episode for every step it did not fly (and for a non-finite step)",
     kDefaultDivergedStepReward, -1e6, 0.0},
};

absl::Status OutOfRange(const OptionDef& d, double v, const std::string& suffix = "") {
  std::ostringstream s;
  s.precision(17);
  if (!std::isfinite(v)) {
    s << d.name << suffix << ": must be finite, got " << v;
  } else {
    s << d.name << suffix << ": " << v << " is outside [" << d.min << ", " << d.max << "]";
  }
  return absl::InvalidArgumentError(s.str());
}

absl::Status CheckDouble(const char* name, const std::optional<double>& v) {
  if (!v) return absl::OkStatus();
  const OptionDef& d = *FindOptionDef(name);
  if (!std::isfinite(*v) || *v < d.min || *v > d.max) return OutOfRange(d, *v);
  return absl::OkStatus();
}

absl::Status CheckInt(const char* name, const std::optional<int64_t>& v) {
  if (!v) return absl::OkStatus();
  const OptionDef& d = *FindOptionDef(name);
  if (static_cast<double>(*v) < d.min || static_cast<double>(*v) > d.max) {
    return OutOfRange(d, static_cast<double>(*v));
  }
  return absl::OkStatus();
}

}  // namespace

std::span<const OptionDef> EpisodeOptionDefs() { return kDefs; }

const OptionDef* FindOptionDef(const std::string& name) {
  for (const OptionDef& d : kDefs) {
    if (name == d.name) return &d;
  }
  return nullptr;
}

absl::Status ValidateEpisodeRequest(const EpisodeRequest& r) {
  for (absl::Status status :
       {CheckDouble("alpha0_deg", r.alpha0_deg), CheckDouble("mach0", r.mach0),
        CheckDouble("h0_m", r.h0_m), CheckDouble("command_mps2", r.command_mps2),
        CheckInt("substeps", r.substeps), CheckInt("max_steps", r.max_steps),
        CheckDouble("alpha_limit_deg", r.alpha_limit_deg),
        CheckDouble("reward_floor", r.reward_floor),
        CheckDouble("diverged_step_reward", r.diverged_step_reward)}) {
    if (!status.ok()) return status;
  }
  if (r.aero_scale) {
    const OptionDef& d = *FindOptionDef("aero_scale");
    for (int i = 0; i < kAeroCoefficientCount; ++i) {
      const double v = (*r.aero_scale)[i];
      if (!std::isfinite(v) || v < d.min || v > d.max) {
        std::ostringstream suffix;  // (operator+ chains trip a GCC 12 -Wrestrict false positive)
        suffix << "[" << i << "] (" << kAeroCoefficientNames[i] << ")";
        return OutOfRange(d, v, suffix.str());
      }
    }
  }
  return absl::OkStatus();
}

namespace {

// Degrees to radians: alpha0 as the sim always converted it, the limit as the
// trainer always did (deg * pi / 180), so a limit set in degrees compares
// exactly as before.
double Alpha0Radians(double deg) { return deg * kDegToRad; }
double AlphaLimitRadians(double deg) { return deg * kPi / 180.0; }

// A value in degrees within the option's bounds that `to_rad` maps back to
// exactly `rad`, so that options echoed from a drawn start reproduce it bit
// for bit when resubmitted: the plain conversion if it does, else the nearest
// such value a few ulps either side (the degrees `rad` came from are one).
double RoundTripDegrees(double rad, double (*to_rad)(double), const char* option) {
  const OptionDef& d = *FindOptionDef(option);
  const double deg = rad * kRadToDeg;
  double up = deg, down = deg;
  for (int i = 0; i < 8; ++i) {
    for (double v : {up, down}) {
      if (to_rad(v) == rad && v >= d.min && v <= d.max) return v;
    }
    up = std::nextafter(up, kInfinity);
    down = std::nextafter(down, -kInfinity);
  }
  return deg;
}

}  // namespace

EpisodeConfig ResolveEpisodeConfig(const EpisodeRequest& r, uint64_t fresh_seed) {
  EpisodeConfig c;
  c.seed = r.seed.value_or(fresh_seed);
  // All three are drawn whatever is set, so fixing one leaves the others'
  // draws unchanged for a given seed.
  util::SplitMix64 rng(c.seed);
  const double alpha_deg = rng.Uniform(-kAlpha0MaxDeg, kAlpha0MaxDeg);
  const double mach = rng.Uniform(kMach0Min, kMach0Max);
  const double h = rng.Uniform(kH0Min, kH0Max);
  c.alpha0_rad = Alpha0Radians(r.alpha0_deg.value_or(alpha_deg));
  c.mach0 = r.mach0.value_or(mach);
  c.h0_m = r.h0_m.value_or(h);
  c.command_mps2 = r.command_mps2.value_or(kDefaultCommand);
  c.reward = r.reward.value_or(RewardVariant::kShaped);
  c.action_mode = r.action_mode.value_or(ActionMode::kGains);
  c.substeps = static_cast<int>(r.substeps.value_or(kDefaultSubsteps));
  c.aero_scale = r.aero_scale.value_or(kUnitAeroScale);
  c.max_steps = static_cast<int>(r.max_steps.value_or(kEpisodeSteps));
  c.alpha_limit_rad = r.alpha_limit_deg ? AlphaLimitRadians(*r.alpha_limit_deg) : kInfinity;
  c.reward_floor = r.reward_floor.value_or(-kInfinity);
  c.diverged_step_reward = r.diverged_step_reward.value_or(kDefaultDivergedStepReward);
  return c;
}

EpisodeRequest ResolvedRequest(const EpisodeConfig& c) {
  EpisodeRequest r;
  r.seed = c.seed;
  r.alpha0_deg = RoundTripDegrees(c.alpha0_rad, Alpha0Radians, "alpha0_deg");
  r.mach0 = c.mach0;
  r.h0_m = c.h0_m;
  r.command_mps2 = c.command_mps2;
  r.reward = c.reward;
  r.action_mode = c.action_mode;
  r.substeps = c.substeps;
  r.aero_scale = c.aero_scale;
  r.max_steps = c.max_steps;
  if (std::isfinite(c.alpha_limit_rad)) {
    r.alpha_limit_deg = RoundTripDegrees(c.alpha_limit_rad, AlphaLimitRadians, "alpha_limit_deg");
  }
  if (std::isfinite(c.reward_floor)) r.reward_floor = c.reward_floor;
  r.diverged_step_reward = c.diverged_step_reward;
  return r;
}

}  // namespace aeropilot::sim
