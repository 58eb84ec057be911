#include "server/eval/request_convert.h"

#include <cmath>
#include <exception>

#include "server/eval/checkpoint_policy.h"
#include "server/sim/constants.h"

namespace aeropilot::eval {
namespace {

std::string CheckGains(const v1::GainVector& g, const std::string& field) {
  const double v[4] = {g.k_dc(), g.k_a(), g.k_i(), g.k_g()};
  static const char* names[4] = {"k_dc", "k_a", "k_i", "k_g"};
  for (int i = 0; i < 4; ++i) {
    if (!std::isfinite(v[i])) return field + "." + names[i] + ": must be finite";
  }
  return {};
}

sim::Gains ToGains(const v1::GainVector& g) { return {g.k_dc(), g.k_a(), g.k_i(), g.k_g()}; }

void ToProto(const sim::Gains& g, v1::GainVector* out) {
  out->set_k_dc(g.k_dc);
  out->set_k_a(g.k_a);
  out->set_k_i(g.k_i);
  out->set_k_g(g.k_g);
}

void FillResponse(const BrokenLoopResponse& r, v1::Response* out) {
  for (size_t i = 0; i < r.t.size(); ++i) {
    out->add_t(r.t[i]);
    out->add_az(r.az[i]);
    out->add_delta(r.delta[i]);
    out->add_alpha(r.alpha[i]);
    out->add_mach(r.mach[i]);
  }
}

}  // namespace

std::shared_ptr<const GainPolicy> MakePolicy(const v1::Policy& p,
                                             std::shared_ptr<const GainPolicy> baseline,
                                             bool allow_paths, std::string* error) {
  try {
    switch (p.kind_case()) {
      case v1::Policy::kConstantGains: {
        *error = CheckGains(p.constant_gains(), "policy.constant_gains");
        if (!error->empty()) return nullptr;
        return std::make_shared<ConstantGainPolicy>(ToGains(p.constant_gains()));
      }
      case v1::Policy::kGainTable: {
        const auto& t = p.gain_table();
        std::vector<sim::Gains> g;
        for (int i = 0; i < t.gains_size(); ++i) g.push_back(ToGains(t.gains(i)));
        auto table = GainTable::Make({t.abs_alpha_deg().begin(), t.abs_alpha_deg().end()},
                                     {t.mach().begin(), t.mach().end()},
                                     {t.h_m().begin(), t.h_m().end()}, g);
        if (!table.ok()) {
          *error = "policy.gain_table." + std::string(table.status().message());
          return nullptr;
        }
        return std::make_shared<GainTablePolicy>(*std::move(table),
                                                 p.name().empty() ? "gain_table" : p.name());
      }
      case v1::Policy::kBaseline:
        if (!baseline) {
          *error = "policy.baseline: this server has no baseline table loaded";
          return nullptr;
        }
        return baseline;
      case v1::Policy::kCheckpoint: {
        auto policy =
            CheckpointGainPolicy::FromBytes(p.checkpoint(), p.name().empty() ? "checkpoint" : p.name());
        if (!policy.ok()) {
          *error = "policy.checkpoint: " + std::string(policy.status().message());
          return nullptr;
        }
        return *policy;
      }
      case v1::Policy::kCheckpointPath:
        if (!allow_paths) {
          *error = "policy.checkpoint_path: reading files is disabled on this server "
                   "(start it with --allow-checkpoint-paths, or send the bytes)";
          return nullptr;
        }
        if (auto policy = CheckpointGainPolicy::FromFile(p.checkpoint_path()); policy.ok()) {
          return *policy;
        } else {
          *error = "policy.checkpoint_path: " + std::string(policy.status().message());
          return nullptr;
        }
      case v1::Policy::KIND_NOT_SET:
        break;
    }
    *error = "policy: set one of constant_gains, gain_table, baseline, checkpoint, "
             "checkpoint_path";
    return nullptr;
  } catch (const std::exception& e) {
    std::string field = "policy";
    switch (p.kind_case()) {
      case v1::Policy::kGainTable: field = "policy.gain_table."; break;
      case v1::Policy::kCheckpoint: field = "policy.checkpoint: "; break;
      case v1::Policy::kCheckpointPath: field = "policy.checkpoint_path: "; break;
      default: field = "policy: "; break;
    }
    *error = field + e.what();
    return nullptr;
  }
}

std::string ResolveScenario(const v1::EpisodeOptions& scenario, const v1::EpisodeOptions* defaults,
                            uint64_t request_seed, uint64_t index, const std::string& prefix,
                            sim::EpisodeConfig* out) {
  v1::EpisodeOptions o;
  if (defaults) o = *defaults;
  if (scenario.aero_scale_size() > 0) o.clear_aero_scale();
  o.MergeFrom(scenario);

  sim::EpisodeRequest r;
  if (o.has_seed()) r.seed = o.seed();
  if (o.has_alpha0_deg()) r.alpha0_deg = o.alpha0_deg();
  if (o.has_mach0()) r.mach0 = o.mach0();
  if (o.has_h0_m()) r.h0_m = o.h0_m();
  if (o.has_command_mps2()) r.command_mps2 = o.command_mps2();
  switch (o.reward()) {
    case v1::REWARD_VARIANT_UNSPECIFIED: break;
    case v1::REWARD_VARIANT_SHAPED: r.reward = sim::RewardVariant::kShaped; break;
    case v1::REWARD_VARIANT_UNSHAPED: r.reward = sim::RewardVariant::kUnshaped; break;
    default: return prefix + ".reward: unknown value " + std::to_string(o.reward());
  }
  if (o.action_mode() != v1::ACTION_MODE_UNSPECIFIED && o.action_mode() != v1::ACTION_MODE_GAINS) {
    return prefix + ".action_mode: the evaluator flies gain policies; only ACTION_MODE_GAINS";
  }
  if (o.has_substeps()) r.substeps = o.substeps();
  if (o.has_max_steps()) r.max_steps = o.max_steps();
  if (o.aero_scale_size() != 0) {
    if (o.aero_scale_size() != sim::kAeroCoefficientCount) {
      return prefix + ".aero_scale: " + std::to_string(o.aero_scale_size()) +
             " factors given, expected 0 or 9";
    }
    sim::AeroScale s;
    for (int i = 0; i < sim::kAeroCoefficientCount; ++i) s[i] = o.aero_scale(i);
    r.aero_scale = s;
  }
  const std::string err = sim::ValidateEpisodeRequest(r);
  if (!err.empty()) return prefix + "." + err;
  if (r.command_mps2 && *r.command_mps2 == 0.0) {
    return prefix + ".command_mps2: must be nonzero (the step metrics are relative to it)";
  }
  if (r.max_steps && *r.max_steps < 2) {
    return prefix + ".max_steps: the step metrics need at least 2 steps";
  }
  *out = sim::ResolveEpisodeConfig(r, SeedFor(request_seed, index));
  return {};
}

void FillResolvedOptions(const sim::EpisodeConfig& c, v1::EpisodeOptions* out) {
  out->set_seed(c.seed);
  out->set_alpha0_deg(c.alpha0_rad * sim::kRadToDeg);
  out->set_mach0(c.mach0);
  out->set_h0_m(c.h0_m);
  out->set_command_mps2(c.command_mps2);
  out->set_reward(c.reward == sim::RewardVariant::kShaped ? v1::REWARD_VARIANT_SHAPED
                                                          : v1::REWARD_VARIANT_UNSHAPED);
  out->set_action_mode(v1::ACTION_MODE_GAINS);
  out->set_substeps(c.substeps);
  out->clear_aero_scale();
  for (double f : c.aero_scale) out->add_aero_scale(f);
  out->set_max_steps(c.max_steps);
}

void FillEpisode(const sim::EpisodeConfig& config, const EpisodeRun& run, bool with_trajectory,
                 v1::EpisodeEvaluation* out) {
  FillResolvedOptions(config, out->mutable_options());
  for (double f : config.aero_scale) out->add_aero_scale(f);
  auto* m = out->mutable_metrics();
  const auto& r = run.metrics;
  m->set_episode_return(r.episode_return);
  m->set_stable(r.stable);
  m->set_terminated(r.terminated);
  m->set_rise_time_s(r.step.rise_time_s);
  m->set_overshoot_pct(r.step.overshoot_pct);
  m->set_undershoot_pct(r.step.undershoot_pct);
  m->set_settling_time_s(r.step.settling_time_s);
  m->set_steady_state_error_pct(r.step.steady_state_error_pct);
  m->set_peak_abs_delta_rad(r.peak_abs_delta_rad);
  m->set_peak_abs_delta_dot_rad_s(r.peak_abs_delta_dot_rad_s);
  m->set_final_error_pct(r.step.final_error_pct);
  if (!with_trajectory) return;
  auto* tr = out->mutable_trajectory();
  for (const auto& s : run.states) {
    auto* st = tr->add_states();
    st->set_t(s.t);
    st->set_alpha(s.alpha);
    st->set_q(s.q);
    st->set_theta(s.theta);
    st->set_mach(s.mach);
    st->set_h(s.h);
    st->set_delta(s.delta);
    st->set_delta_dot(s.delta_dot);
    st->set_az(s.az);
    st->set_az_ref(s.az_ref);
    st->set_x_i(s.x_i);
    st->set_az_cmd(s.az_cmd);
    st->set_step(s.step);
  }
  for (const auto& g : run.gains) ToProto(g, tr->add_gains());
}

void FillSummary(const BatchSummary& s, v1::EvaluationSummary* out) {
  out->set_episodes(static_cast<uint32_t>(s.episodes));
  out->set_fraction_stable(s.fraction_stable);
  out->set_median_return(s.median_return);
  for (const auto& m : s.metrics) {
    auto* p = out->add_metrics();
    p->set_metric(m.metric);
    p->set_median(m.median);
    p->set_p10(m.p10);
    p->set_p90(m.p90);
    p->set_worst(m.worst);
    p->set_mean(m.mean);
  }
}

void FillHeightMargins(const HeightMarginResult& r, bool with_responses, v1::HeightMargins* out) {
  out->set_height_m(r.height_m);
  out->set_gm_db(r.gm_db);
  out->set_pm_deg(r.pm_deg);
  out->set_gm_pass(r.gm_pass);
  out->set_pm_pass(r.pm_pass);
  out->set_critical_gain(r.critical_gain);
  out->set_critical_delay_s(r.critical_delay_s);
  out->set_oscillation_hz(r.oscillation_hz);
  auto* l = out->mutable_linear();
  if (r.linear_ok) {
    l->set_closed_loop_stable(r.linear.margins.closed_loop_stable);
    l->set_gm_db(r.linear.margins.gm_db);
    l->set_pm_deg(r.linear.margins.pm_deg);
    l->set_phase_crossover_hz(r.linear.margins.phase_crossover_rad_s / (2 * sim::kPi));
    l->set_gain_crossover_hz(r.linear.margins.gain_crossover_rad_s / (2 * sim::kPi));
    l->set_alpha_trim_rad(r.linear.trim.alpha);
    l->set_delta_trim_rad(r.linear.trim.delta);
    l->set_critical_delay_s(r.linear.margins.critical_delay_s);
  }
  if (with_responses) {
    FillResponse(r.nominal, out->mutable_nominal_response());
    FillResponse(r.at_critical_gain, out->mutable_gain_response());
    FillResponse(r.at_critical_delay, out->mutable_delay_response());
  }
}

}  // namespace aeropilot::eval
