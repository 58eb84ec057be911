// libFuzzer target over the simulation entry points a request reaches:
// ValidateEpisodeRequest on arbitrary options (NaN, infinities, huge and
// negative integers), ResolveEpisodeConfig + Episode::Reset on the valid ones,
// then Episode::Step with arbitrary actions, validated ones as the server
// would pass them and unvalidated ones of the right length (non-finite gains
// must end in a terminated episode, never in UB). Sanitizers catch memory and
// UB errors; AEROPILOT_FUZZ_CHECK the contracts of the headers.
#include <fuzzer/FuzzedDataProvider.h>

#include <array>
#include <cmath>
#include <cstring>
#include <cstdint>
#include <string>

#include "fuzz/fuzz_check.h"
#include "fuzz/fuzz_values.h"
#include "server/sim/action_space.h"
#include "server/sim/episode.h"
#include "server/sim/options.h"

namespace {

using namespace aeropilot::sim;
using aeropilot::fuzz::ConsumeDouble;

// Steps per input: enough to reach divergence and truncation with a small
// max_steps, few enough to keep thousands of executions per second.
constexpr int kMaxStepsPerInput = 24;
// The fuzzer does not need 1000 RK4 substeps to find bugs; more is only slower.
constexpr int64_t kMaxFuzzSubsteps = 50;

std::optional<double> MaybeDouble(FuzzedDataProvider& data, const char* name) {
  if (!data.ConsumeBool()) return std::nullopt;
  const OptionDef* d = FindOptionDef(name);
  return ConsumeDouble(data, d->min, d->max);
}

std::optional<int64_t> MaybeInt(FuzzedDataProvider& data, int64_t typical_max) {
  if (!data.ConsumeBool()) return std::nullopt;
  return data.ConsumeBool() ? data.ConsumeIntegral<int64_t>()
                            : data.ConsumeIntegralInRange<int64_t>(-2, typical_max + 2);
}

EpisodeRequest ConsumeRequest(FuzzedDataProvider& data) {
  EpisodeRequest r;
  if (data.ConsumeBool()) r.seed = data.ConsumeIntegral<uint64_t>();
  r.alpha0_deg = MaybeDouble(data, "alpha0_deg");
  r.mach0 = MaybeDouble(data, "mach0");
  r.h0_m = MaybeDouble(data, "h0_m");
  r.command_mps2 = MaybeDouble(data, "command_mps2");
  if (data.ConsumeBool()) r.reward = data.ConsumeBool() ? RewardVariant::kShaped
                                                        : RewardVariant::kUnshaped;
  if (data.ConsumeBool()) r.action_mode = data.ConsumeBool() ? ActionMode::kGains
                                                             : ActionMode::kFin;
  r.substeps = MaybeInt(data, kMaxFuzzSubsteps);
  if (data.ConsumeBool()) {
    AeroScale scale;
    const OptionDef* d = FindOptionDef("aero_scale");
    for (double& v : scale) v = ConsumeDouble(data, d->min, d->max);
    r.aero_scale = scale;
  }
  r.max_steps = MaybeInt(data, 2 * kMaxStepsPerInput);
  r.alpha_limit_deg = MaybeDouble(data, "alpha_limit_deg");
  r.reward_floor = MaybeDouble(data, "reward_floor");
  r.diverged_step_reward = MaybeDouble(data, "diverged_step_reward");
  return r;
}

bool InBounds(double v, const char* name) {
  const OptionDef* d = FindOptionDef(name);
  return v >= d->min && v <= d->max;
}

void CheckResolved(const EpisodeRequest& r, const EpisodeConfig& c) {
  AEROPILOT_FUZZ_CHECK(std::fabs(c.alpha0_rad * kRadToDeg) <= kAlpha0MaxDeg + 1e-9,
                       "alpha0 %g rad", c.alpha0_rad);
  AEROPILOT_FUZZ_CHECK(InBounds(c.mach0, "mach0"), "mach0 %g", c.mach0);
  AEROPILOT_FUZZ_CHECK(InBounds(c.h0_m, "h0_m"), "h0 %g", c.h0_m);
  AEROPILOT_FUZZ_CHECK(c.substeps >= 1 && c.substeps <= 1000, "substeps %d", c.substeps);
  AEROPILOT_FUZZ_CHECK(c.max_steps >= 1, "max_steps %d", c.max_steps);
  if (r.seed) AEROPILOT_FUZZ_CHECK(c.seed == *r.seed, "seed not kept");
  // The options in effect resolve to the same config, bit for bit.
  const EpisodeRequest echoed = ResolvedRequest(c);
  AEROPILOT_FUZZ_CHECK(ValidateEpisodeRequest(echoed).ok(), "echoed options invalid");
  const EpisodeConfig again = ResolveEpisodeConfig(echoed, ~c.seed);
  AEROPILOT_FUZZ_CHECK(std::memcmp(&again.alpha0_rad, &c.alpha0_rad, sizeof(double)) == 0 &&
                           again.mach0 == c.mach0 && again.h0_m == c.h0_m &&
                           again.seed == c.seed && again.aero_scale == c.aero_scale &&
                           std::memcmp(&again.alpha_limit_rad, &c.alpha_limit_rad,
                                       sizeof(double)) == 0 &&
                           again.reward_floor == c.reward_floor &&
                           again.diverged_step_reward == c.diverged_step_reward,
                       "echoed options resolve to another episode (alpha0 %.17g)", c.alpha0_rad);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* bytes, size_t size) {
  FuzzedDataProvider data(bytes, size);
  const EpisodeRequest request = ConsumeRequest(data);
  const absl::Status validity = ValidateEpisodeRequest(request);
  if (!validity.ok()) {
    const std::string error(validity.message());
    // "<field>...: <why>" with a known field name.
    const std::string field = error.substr(0, error.find_first_of("[:"));
    AEROPILOT_FUZZ_CHECK(FindOptionDef(field) != nullptr, "unnamed error '%s'", error.c_str());
    return 0;
  }
  if (request.substeps && *request.substeps > kMaxFuzzSubsteps) return 0;

  const EpisodeConfig config = ResolveEpisodeConfig(request, data.ConsumeIntegral<uint64_t>());
  CheckResolved(request, config);
  Episode episode;
  episode.Reset(config);
  std::array<double, kMaxObservationSize> observation;
  const int expected_obs = config.action_mode == ActionMode::kGains ? 3 : 6;
  AEROPILOT_FUZZ_CHECK(episode.Observe(observation) == expected_obs, "observation size");

  const auto space = ActionSpace(config.action_mode);
  for (int i = 0; i < kMaxStepsPerInput && !episode.done() && data.remaining_bytes() > 0; ++i) {
    std::array<double, kMaxActionSize> action{};
    for (size_t k = 0; k < space.size(); ++k) {
      action[k] = ConsumeDouble(data, space[k].low, space[k].high);
    }
    const std::span<const double> span(action.data(), space.size());
    const bool valid = ValidateAction(config.action_mode, span).ok();
    bool finite = true;
    for (double v : span) finite = finite && std::isfinite(v);
    AEROPILOT_FUZZ_CHECK(valid == finite, "ValidateAction disagrees with isfinite");
    // Half of the invalid actions are dropped (the server's path), half are
    // stepped anyway to prove Step itself cannot be driven into UB.
    if (!valid && data.ConsumeBool()) continue;

    const int before = episode.step();
    const StepOutcome out = episode.Step(span);
    AEROPILOT_FUZZ_CHECK(episode.step() == before + 1, "step counter");
    AEROPILOT_FUZZ_CHECK(!std::isnan(out.reward) && out.reward <= 0.0, "reward %g", out.reward);
    AEROPILOT_FUZZ_CHECK(!(out.terminated || out.truncated) || episode.done(), "done flag");
    AEROPILOT_FUZZ_CHECK(out.truncated == (episode.step() >= config.max_steps) || out.terminated,
                         "truncation at %d of %d", episode.step(), config.max_steps);
    AEROPILOT_FUZZ_CHECK(episode.Observe(observation) == expected_obs, "observation size");
    if (!out.terminated) {
      AEROPILOT_FUZZ_CHECK(out.reward >= config.reward_floor, "reward %g under the floor %g",
                           out.reward, config.reward_floor);
      AEROPILOT_FUZZ_CHECK(std::abs(episode.state()[kAlpha]) <= config.alpha_limit_rad,
                           "alive past the alpha limit");
      for (int k = 0; k < expected_obs; ++k) {
        AEROPILOT_FUZZ_CHECK(std::isfinite(observation[k]), "non-finite observation %d alive", k);
      }
    }
  }
  return 0;
}
