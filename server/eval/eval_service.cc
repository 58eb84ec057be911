#include "server/eval/eval_service.h"

#include <atomic>
#include <chrono>
#include <cmath>
#include <future>
#include <sstream>
#include <thread>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "server/eval/request_convert.h"
#include "server/sim/constants.h"
#include "server/sim/options.h"

namespace aeropilot::eval {
namespace {

constexpr uint32_t kDefaultCount = 200;
constexpr double kDefaultUncertainty = 0.4;

constexpr uint32_t kMaxDecisionInterval = 1000;

absl::Status Invalid(const std::string& msg) { return absl::InvalidArgumentError(msg); }

// A request over one of this server's configured budgets (as the env server's
// batch limit): the same request may be fine on a server with other limits.
absl::Status OverLimit(const std::string& msg) { return absl::ResourceExhaustedError(msg); }

bool DeadlinePassed(const grpc::ServerContext* ctx) {
  return ctx->deadline() != std::chrono::system_clock::time_point::max() &&
         std::chrono::system_clock::now() >= ctx->deadline();
}

// Runs `work` on its own thread; meanwhile streams Progress and watches for
// cancellation and the deadline, raising `stop` for the work to see.
template <typename Response>
absl::Status Supervise(grpc::ServerContext* ctx, grpc::ServerWriter<Response>* writer,
                       const std::string& stage, uint32_t total,
                       const std::function<void(const std::atomic<bool>&,
                                                std::atomic<uint32_t>&)>& work) {
  std::atomic<bool> stop{false};
  std::atomic<uint32_t> done{0};
  auto future = std::async(std::launch::async, [&] { work(stop, done); });
  uint32_t reported = UINT32_MAX;
  bool deadline = false;
  while (future.wait_for(std::chrono::milliseconds(100)) != std::future_status::ready) {
    if (ctx->IsCancelled() || DeadlinePassed(ctx)) {
      deadline = DeadlinePassed(ctx);
      stop = true;
      continue;
    }
    const uint32_t d = done.load();
    if (d != reported) {
      Response r;
      auto* p = r.mutable_progress();
      p->set_stage(stage);
      p->set_done(d);
      p->set_total(total);
      if (!writer->Write(r)) stop = true;  // the client is gone
      reported = d;
    }
  }
  future.get();
  if (stop || ctx->IsCancelled()) {
    if (deadline || DeadlinePassed(ctx)) {
      return absl::DeadlineExceededError(stage + ": deadline exceeded after " +
                                         std::to_string(done.load()) + " of " +
                                         std::to_string(total));
    }
    return absl::CancelledError(stage + ": cancelled");
  }
  return absl::OkStatus();
}

absl::Status CheckRange(const std::string& field, double v, double lo, double hi) {
  std::ostringstream s;
  s.precision(10);
  if (!std::isfinite(v)) {
    s << field << ": must be finite, got " << v;
  } else if (v < lo || v > hi) {
    s << field << ": " << v << " is outside [" << lo << ", " << hi << "]";
  } else {
    return absl::OkStatus();
  }
  return Invalid(s.str());
}

// The request's decision interval, else the policy's own.
absl::StatusOr<int> DecisionInterval(const v1::Policy& p, const GainPolicy& policy) {
  if (!p.has_decision_interval()) return policy.decision_interval();
  if (p.decision_interval() < 1 || p.decision_interval() > kMaxDecisionInterval) {
    return Invalid("policy.decision_interval: " + std::to_string(p.decision_interval()) +
                   " is outside [1, " + std::to_string(kMaxDecisionInterval) + "]");
  }
  return static_cast<int>(p.decision_interval());
}

// The evaluator's own rule on top of the protocol's conversion: a scenario
// whose options (and defaults) set no alpha_limit_deg ends at the evaluator's
// default limit, converted by the sim as a set limit would be.
absl::StatusOr<sim::EpisodeConfig> ResolveWithEvalDefaults(const v1::EpisodeOptions& scenario,
                                                           const v1::EpisodeOptions* defaults,
                                                           uint64_t request_seed, uint64_t index,
                                                           const std::string& prefix) {
  absl::StatusOr<sim::EpisodeConfig> config =
      ResolveScenario(scenario, defaults, request_seed, index, prefix);
  if (!config.ok()) return config.status();
  if (!scenario.has_alpha_limit_deg() && !(defaults && defaults->has_alpha_limit_deg())) {
    sim::EpisodeRequest limit;
    limit.alpha_limit_deg = kDefaultAlphaLimitDeg;
    config->alpha_limit_rad = sim::ResolveEpisodeConfig(limit, config->seed).alpha_limit_rad;
  }
  return config;
}

}  // namespace

grpc::Status ToGrpcStatus(const absl::Status& s) {
  if (s.ok()) return grpc::Status::OK;
  return grpc::Status(static_cast<grpc::StatusCode>(s.code()), std::string(s.message()));
}

grpc::Status EvalServiceImpl::Evaluate(grpc::ServerContext* ctx, const v1::EvaluateRequest* req,
                                       grpc::ServerWriter<v1::EvaluateResponse>* writer) {
  return ToGrpcStatus(RunEvaluate(ctx, req, writer));
}

grpc::Status EvalServiceImpl::Robustness(grpc::ServerContext* ctx,
                                         const v1::RobustnessRequest* req,
                                         grpc::ServerWriter<v1::RobustnessResponse>* writer) {
  return ToGrpcStatus(RunRobustness(ctx, req, writer));
}

grpc::Status EvalServiceImpl::Margins(grpc::ServerContext* ctx, const v1::MarginsRequest* req,
                                      grpc::ServerWriter<v1::MarginsResponse>* writer) {
  return ToGrpcStatus(RunMargins(ctx, req, writer));
}

absl::Status EvalServiceImpl::RunEvaluate(grpc::ServerContext* ctx,
                                          const v1::EvaluateRequest* req,
                                          grpc::ServerWriter<v1::EvaluateResponse>* writer) const {
  absl::StatusOr<std::shared_ptr<const GainPolicy>> policy =
      MakePolicy(req->policy(), options_.baseline, Checkpoints());
  if (!policy.ok()) return policy.status();
  absl::StatusOr<int> interval = DecisionInterval(req->policy(), **policy);
  if (!interval.ok()) return interval.status();
  const bool explicit_scenarios = req->scenarios_size() > 0;
  if (explicit_scenarios && req->count() != 0 && req->count() != uint32_t(req->scenarios_size())) {
    return Invalid("count: give either scenarios or count (got " +
                   std::to_string(req->scenarios_size()) + " scenarios and count " +
                   std::to_string(req->count()) + ")");
  }
  const uint32_t n = explicit_scenarios ? req->scenarios_size()
                                        : (req->count() ? req->count() : kDefaultCount);
  if (n > options_.max_episodes) {
    return OverLimit("count: " + std::to_string(n) + " episodes exceed this server's limit of " +
                   std::to_string(options_.max_episodes));
  }
  const bool traj = req->include_trajectories();
  if (traj && n > options_.max_trajectories) {
    return OverLimit("include_trajectories: at most " + std::to_string(options_.max_trajectories) +
                   " episodes with trajectories per request, asked for " + std::to_string(n));
  }
  std::vector<sim::EpisodeConfig> configs(n);
  const v1::EpisodeOptions empty;
  for (uint32_t i = 0; i < n; ++i) {
    const auto& sc = explicit_scenarios ? req->scenarios(i) : empty;
    const std::string prefix =
        explicit_scenarios ? "scenarios[" + std::to_string(i) + "]" : "defaults";
    absl::StatusOr<sim::EpisodeConfig> config =
        ResolveWithEvalDefaults(sc, &req->defaults(), req->seed(), i, prefix);
    if (!config.ok()) return config.status();
    configs[i] = *std::move(config);
  }
  if (absl::Status work = CheckRequestWork(
          configs, traj, options_.request_limits, "count",
          [&](size_t i) {
            return explicit_scenarios ? "scenarios[" + std::to_string(i) + "]"
                                      : std::string("defaults");
          });
      !work.ok()) {
    return work;
  }
  std::vector<EpisodeRun> runs;
  const absl::Status st =
      Supervise(ctx, writer, "episodes", n, [&](const std::atomic<bool>& stop, auto& done) {
        RunEpisodes(**policy, configs, *interval, traj, options_.threads_per_request, &stop, &done,
                    &runs);
      });
  if (!st.ok()) return st;
  v1::EvaluateResponse resp;
  auto* res = resp.mutable_result();
  res->set_policy_name(req->policy().name().empty() ? (*policy)->Label() : req->policy().name());
  res->set_decision_interval(*interval);
  res->set_default_alpha_limit_deg(kDefaultAlphaLimitDeg);
  FillSummary(Summarise(runs), res->mutable_summary());
  if (req->include_episodes() || traj) {
    for (uint32_t i = 0; i < n; ++i) FillEpisode(configs[i], runs[i], traj, res->add_episodes());
  }
  writer->Write(resp);
  return absl::OkStatus();
}

absl::Status EvalServiceImpl::RunRobustness(
    grpc::ServerContext* ctx, const v1::RobustnessRequest* req,
    grpc::ServerWriter<v1::RobustnessResponse>* writer) const {
  absl::StatusOr<std::shared_ptr<const GainPolicy>> policy =
      MakePolicy(req->policy(), options_.baseline, Checkpoints());
  if (!policy.ok()) return policy.status();
  absl::StatusOr<int> interval = DecisionInterval(req->policy(), **policy);
  if (!interval.ok()) return interval.status();
  const double u = req->has_uncertainty() ? req->uncertainty() : kDefaultUncertainty;
  if (!std::isfinite(u) || u < 0.0 || u >= 1.0) {
    return Invalid("uncertainty: " + std::to_string(u) + " is outside [0, 1)");
  }
  const uint32_t n = req->samples() ? req->samples() : kDefaultCount;
  if (n > options_.max_episodes) {
    return OverLimit("samples: " + std::to_string(n) + " exceed this server's limit of " +
                   std::to_string(options_.max_episodes));
  }
  const bool traj = req->include_trajectories();
  if (traj && n > options_.max_trajectories) {
    return OverLimit("include_trajectories: at most " + std::to_string(options_.max_trajectories) +
                   " samples with trajectories per request, asked for " + std::to_string(n));
  }
  // Default scenario: SPEC's robustness case, alpha0 0, Mach 3, 10 km.
  std::vector<v1::EpisodeOptions> scenarios(req->scenarios().begin(), req->scenarios().end());
  if (scenarios.empty()) {
    v1::EpisodeOptions d;
    d.set_alpha0_deg(0.0);
    d.set_mach0(3.0);
    d.set_h0_m(10000.0);
    scenarios.push_back(d);
  }
  for (size_t j = 0; j < scenarios.size(); ++j) {
    if (scenarios[j].aero_scale_size() != 0) {
      return Invalid("scenarios[" + std::to_string(j) +
                     "].aero_scale: must be empty (the samples draw it)");
    }
  }
  std::vector<sim::EpisodeConfig> configs(n);
  for (uint32_t i = 0; i < n; ++i) {
    const size_t j = i % scenarios.size();
    absl::StatusOr<sim::EpisodeConfig> config = ResolveWithEvalDefaults(
        scenarios[j], nullptr, req->seed(), i, "scenarios[" + std::to_string(j) + "]");
    if (!config.ok()) return config.status();
    configs[i] = *std::move(config);
    configs[i].aero_scale = DrawAeroScale(SeedFor(~req->seed(), i), u);
  }
  if (absl::Status work = CheckRequestWork(
          configs, traj, options_.request_limits, "samples",
          [&](size_t i) { return "scenarios[" + std::to_string(i % scenarios.size()) + "]"; });
      !work.ok()) {
    return work;
  }
  std::vector<EpisodeRun> runs;
  const absl::Status st =
      Supervise(ctx, writer, "samples", n, [&](const std::atomic<bool>& stop, auto& done) {
        RunEpisodes(**policy, configs, *interval, traj, options_.threads_per_request, &stop, &done,
                    &runs);
      });
  if (!st.ok()) return st;
  v1::RobustnessResponse resp;
  auto* res = resp.mutable_result();
  res->set_policy_name(req->policy().name().empty() ? (*policy)->Label() : req->policy().name());
  res->set_uncertainty(u);
  res->set_decision_interval(*interval);
  res->set_default_alpha_limit_deg(kDefaultAlphaLimitDeg);
  FillSummary(Summarise(runs), res->mutable_summary());
  if (req->include_samples() || traj) {
    for (uint32_t i = 0; i < n; ++i) FillEpisode(configs[i], runs[i], traj, res->add_samples());
  }
  writer->Write(resp);
  return absl::OkStatus();
}

absl::Status EvalServiceImpl::RunMargins(grpc::ServerContext* ctx,
                                         const v1::MarginsRequest* req,
                                         grpc::ServerWriter<v1::MarginsResponse>* writer) const {
  absl::StatusOr<std::shared_ptr<const GainPolicy>> policy =
      MakePolicy(req->policy(), options_.baseline, Checkpoints());
  if (!policy.ok()) return policy.status();
  absl::StatusOr<int> interval = DecisionInterval(req->policy(), **policy);
  if (!interval.ok()) return interval.status();
  std::vector<double> heights(req->heights_m().begin(), req->heights_m().end());
  if (heights.empty()) heights = {6000.0, 8000.0, 10000.0};
  if (heights.size() > options_.max_heights) {
    return OverLimit("heights_m: at most " + std::to_string(options_.max_heights) + " heights");
  }
  const sim::OptionDef* h_def = sim::FindOptionDef("h0_m");
  const sim::OptionDef* m_def = sim::FindOptionDef("mach0");
  const sim::OptionDef* a_def = sim::FindOptionDef("alpha0_deg");
  const sim::OptionDef* c_def = sim::FindOptionDef("command_mps2");
  for (size_t i = 0; i < heights.size(); ++i) {
    if (absl::Status st = CheckRange("heights_m[" + std::to_string(i) + "]", heights[i],
                                     h_def->min, h_def->max);
        !st.ok()) {
      return st;
    }
  }
  MarginOptions o;
  o.decision_interval = *interval;
  if (req->has_mach0()) o.mach0 = req->mach0();
  if (req->has_alpha0_deg()) o.alpha0_rad = req->alpha0_deg() * sim::kDegToRad;
  if (req->has_command_mps2()) o.command_mps2 = req->command_mps2();
  if (req->has_duration_s()) o.duration_s = req->duration_s();
  if (req->has_substeps()) o.substeps = static_cast<int>(req->substeps());
  for (auto e : {CheckRange("mach0", o.mach0, m_def->min, m_def->max),
                 CheckRange("alpha0_deg", o.alpha0_rad * sim::kRadToDeg, a_def->min, a_def->max),
                 CheckRange("command_mps2", o.command_mps2, c_def->min, c_def->max),
                 CheckRange("duration_s", o.duration_s, 1.0, 20.0),
                 CheckRange("substeps", o.substeps, 1, 1000)}) {
    if (!e.ok()) return e;
  }
  if (o.command_mps2 == 0.0) return Invalid("command_mps2: must be nonzero");
  std::vector<HeightMarginResult> results(heights.size());
  const absl::Status st = Supervise(
      ctx, writer, "heights", static_cast<uint32_t>(heights.size()),
      [&](const std::atomic<bool>& stop, auto& done) {
        ParallelFor(heights.size(), options_.threads_per_request, &stop, [&](size_t i) {
          results[i] = ComputeMargins(**policy, heights[i], o, &stop);
          done.fetch_add(1);
        });
      });
  if (!st.ok()) return st;
  v1::MarginsResponse resp;
  auto* res = resp.mutable_result();
  res->set_policy_name(req->policy().name().empty() ? (*policy)->Label() : req->policy().name());
  res->set_decision_interval(*interval);
  for (const auto& r : results) FillHeightMargins(r, req->include_responses(), res->add_heights());
  writer->Write(resp);
  return absl::OkStatus();
}

}  // namespace aeropilot::eval
