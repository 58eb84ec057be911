#include "server/sim/episode.h"

#include <algorithm>
#include <cmath>

#include "server/sim/initial_state.h"
#include "server/sim/observation.h"

namespace aeropilot::sim {
namespace {

bool AllFinite(const PlantState& x) {
  for (double v : x) {
    if (!std::isfinite(v)) return false;
  }
  return true;
}

}  // namespace

Episode::Episode() : reference_(kControlDt) { Reset(EpisodeConfig{}); }

void Episode::Reset(const EpisodeConfig& config) {
  config_ = config;
  model_ = AirframeModel{};
  model_.aero = AeroCoefficients::Scaled(config.aero_scale);
  reference_.Reset();
  x_ = LevelFlightState(config.alpha0_rad, config.mach0, config.h0_m);
  az_ = NormalAcceleration(model_, x_);
  step_ = 0;
  done_ = false;
}

double Episode::AzTarget() const {
  return config_.reward == RewardVariant::kShaped ? reference_.output() : config_.command_mps2;
}

StepOutcome Episode::Step(std::span<const double> action) {
  const auto space = ActionSpace(config_.action_mode);
  ControlInput u;
  if (config_.action_mode == ActionMode::kGains) {
    double g[4];
    for (int i = 0; i < 4; ++i) g[i] = std::clamp(action[i], space[i].low, space[i].high);
    u.mode = ControlInput::Mode::kThreeLoop;
    u.gains = Gains::FromArray(g);
    u.az_cmd = config_.command_mps2;
  } else {
    u.mode = ControlInput::Mode::kDirectFin;
    u.fin_command = std::clamp(action[0], space[0].low, space[0].high);
  }

  AdvanceClosedLoop(model_, u, kControlDt, config_.substeps, x_);
  reference_.Step(config_.command_mps2);
  ++step_;

  StepOutcome out;
  az_ = NormalAcceleration(model_, x_);
  const double remaining = config_.max_steps - step_;
  const double reward = AllFinite(x_) && std::isfinite(az_)
                            ? TrackingReward(weights_, az_, AzTarget(), x_[kDeltaDot])
                            : kInfinity;
  if (!std::isfinite(reward)) {
    // No reward can be computed: the step itself is charged as diverged too.
    // Written as "this step's charge plus the remaining steps' charge", the
    // order of operations of the alpha-limit branch below (and of the
    // trainer's rule before the rule moved here), so both agree to the bit.
    out.terminated = true;
    out.reward = config_.diverged_step_reward + config_.diverged_step_reward * remaining;
  } else {
    out.reward = std::max(reward, config_.reward_floor);
    if (std::abs(x_[kAlpha]) > config_.alpha_limit_rad) {
      out.terminated = true;
      out.reward += config_.diverged_step_reward * remaining;
    } else {
      out.truncated = step_ >= config_.max_steps;
    }
  }
  done_ = out.terminated || out.truncated;
  return out;
}

int Episode::Observe(std::span<double> out) const {
  return sim::Observe(config_.action_mode, x_, az_, AzTarget(), out);
}

EpisodeSnapshot Episode::Snapshot() const {
  return {step_ * kControlDt, x_[kAlpha], x_[kQ], x_[kTheta], x_[kMach], x_[kH],
          x_[kDelta], x_[kDeltaDot], az_, AzTarget(), x_[kXi], config_.command_mps2, step_};
}

}  // namespace aeropilot::sim
