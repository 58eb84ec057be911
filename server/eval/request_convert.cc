#include "server/eval/request_convert.h"

#include <cmath>
#include <exception>

#include "server/eval/checkpoint_policy.h"
#include "server/protocol/episode_options.h"
#include "server/protocol/episode_result.h"
#include "server/protocol/field_status.h"
#include "server/sim/constants.h"

namespace aeropilot::eval {
namespace {

absl::Status CheckGains(const v1::GainVector& g, const std::string& field) {
  const double v[4] = {g.k_dc(), g.k_a(), g.k_i(), g.k_g()};
  static const char* names[4] = {"k_dc", "k_a", "k_i", "k_g"};
  for (int i = 0; i < 4; ++i) {
    if (!std::isfinite(v[i])) {
      return absl::InvalidArgumentError(field + "." + names[i] + ": must be finite");
    }
  }
  return absl::OkStatus();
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

// `status` with its code kept and the field path before its message.
absl::Status InField(const std::string& field, const absl::Status& status) {
  return absl::Status(status.code(), field + std::string(status.message()));
}

}  // namespace

absl::StatusOr<std::shared_ptr<const GainPolicy>> MakePolicy(
    const v1::Policy& p, std::shared_ptr<const GainPolicy> baseline,
    const CheckpointSource& checkpoints) {
  switch (p.kind_case()) {
    case v1::Policy::kConstantGains: {
      if (absl::Status valid = CheckGains(p.constant_gains(), "policy.constant_gains");
          !valid.ok()) {
        return valid;
      }
      return std::make_shared<ConstantGainPolicy>(ToGains(p.constant_gains()));
    }
    case v1::Policy::kGainTable: {
      const auto& t = p.gain_table();
      std::vector<sim::Gains> g;
      for (int i = 0; i < t.gains_size(); ++i) g.push_back(ToGains(t.gains(i)));
      auto table = GainTable::Make({t.abs_alpha_deg().begin(), t.abs_alpha_deg().end()},
                                   {t.mach().begin(), t.mach().end()},
                                   {t.h_m().begin(), t.h_m().end()}, g);
      if (!table.ok()) return InField("policy.gain_table.", table.status());
      return std::make_shared<GainTablePolicy>(*std::move(table),
                                               p.name().empty() ? "gain_table" : p.name());
    }
    case v1::Policy::kBaseline:
      if (!baseline) {
        return absl::InvalidArgumentError(
            "policy.baseline: this server has no baseline table loaded");
      }
      return baseline;
    case v1::Policy::kCheckpoint: {
      auto policy = CheckpointGainPolicy::FromBytes(
          p.checkpoint(), p.name().empty() ? "checkpoint" : p.name(), checkpoints.limits);
      if (!policy.ok()) return InField("policy.checkpoint: ", policy.status());
      return *policy;
    }
    case v1::Policy::kCheckpointPath: {
      if (!checkpoints.directory) {
        return absl::InvalidArgumentError(
            "policy.checkpoint_path: reading files is disabled on this server "
            "(start it with --checkpoint-dir DIR, or send the bytes)");
      }
      absl::StatusOr<std::string> bytes =
          checkpoints.directory->Read(p.checkpoint_path(), checkpoints.limits.max_bytes);
      if (!bytes.ok()) return bytes.status();
      auto policy = CheckpointGainPolicy::FromBytes(
          *bytes, p.name().empty() ? p.checkpoint_path() : p.name(), checkpoints.limits);
      if (!policy.ok()) return InField("policy.checkpoint_path: ", policy.status());
      return *policy;
    }
    case v1::Policy::KIND_NOT_SET:
      break;
  }
  return absl::InvalidArgumentError(
      "policy: set one of constant_gains, gain_table, baseline, checkpoint, checkpoint_path");
}

absl::StatusOr<sim::EpisodeConfig> ResolveScenario(const v1::EpisodeOptions& scenario,
                                                   const v1::EpisodeOptions* defaults,
                                                   uint64_t request_seed, uint64_t index,
                                                   const std::string& prefix) {
  v1::EpisodeOptions o;
  if (defaults) o = *defaults;
  if (scenario.aero_scale_size() > 0) o.clear_aero_scale();
  o.MergeFrom(scenario);

  absl::StatusOr<sim::EpisodeRequest> r = protocol::ToEpisodeRequest(o);
  if (!r.ok()) return protocol::PrefixField(prefix, r.status());
  if (r->action_mode && *r->action_mode != sim::ActionMode::kGains) {
    return absl::InvalidArgumentError(
        prefix + ".action_mode: the evaluator flies gain policies; only ACTION_MODE_GAINS");
  }
  if (r->command_mps2 && *r->command_mps2 == 0.0) {
    return absl::InvalidArgumentError(
        prefix + ".command_mps2: must be nonzero (the step metrics are relative to it)");
  }
  if (r->max_steps && *r->max_steps < 2) {
    return absl::InvalidArgumentError(prefix +
                                      ".max_steps: the step metrics need at least 2 steps");
  }
  return sim::ResolveEpisodeConfig(*r, SeedFor(request_seed, index));
}

void FillEpisode(const sim::EpisodeConfig& config, const EpisodeRun& run, bool with_trajectory,
                 v1::EpisodeEvaluation* out) {
  protocol::FillResolvedOptions(config, out->mutable_options());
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
  for (const auto& s : run.states) protocol::FillState(s, tr->add_states());
  for (const auto& g : run.gains) ToProto(g, tr->add_gains());
}

void FillSummary(const BatchSummary& s, v1::EvaluationSummary* out) {
  out->set_episodes(static_cast<uint32_t>(s.episodes));
  out->set_diverged(static_cast<uint32_t>(s.diverged));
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
  out->set_oscillation_measured_on(r.oscillation_measured_on);
  out->set_pm_reliable(r.pm_reliable);
  out->set_pm_unreliable_reason(r.pm_unreliable_reason);
  out->set_pm_verdict_basis(r.pm_verdict_basis);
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
