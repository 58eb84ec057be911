// Conversions between the EvalService protocol and the evaluation core, with
// the validation that names the offending field ("policy.constant_gains.k_g:
// must be finite", "scenarios[3].substeps: 0 is outside [1, 1000]"). The
// episode options go through aeropilot_protocol (the env service's
// conversion); only the evaluator's own rules are added here.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "aeropilot/v1/eval.pb.h"
#include "nn/checkpoint_limits.h"
#include "server/eval/batch.h"
#include "server/eval/checkpoint_directory.h"
#include "server/eval/gain_policy.h"
#include "server/eval/margins.h"
#include "server/sim/options.h"

namespace aeropilot::eval {

// Where and how a request's checkpoint is read: `directory` (null: no
// checkpoint_path on this server) and the decoding limits.
struct CheckpointSource {
  const CheckpointDirectory* directory = nullptr;
  nn::CheckpointLimits limits;
};

// Policy message -> GainPolicy. `baseline` is what BaselinePolicy means.
// Bad input: INVALID_ARGUMENT "<field>: <why>"; a checkpoint over a limit:
// RESOURCE_EXHAUSTED naming it.
absl::StatusOr<std::shared_ptr<const GainPolicy>> MakePolicy(
    const v1::Policy& p, std::shared_ptr<const GainPolicy> baseline,
    const CheckpointSource& checkpoints);

// One scenario (`defaults` merged under it; may be null) -> resolved config;
// the item's seed is SeedFor(request_seed, index) when the scenario leaves it
// unset. On top of the protocol's checks: only gains mode, a nonzero command
// and at least 2 steps (the step metrics need them). Bad input:
// INVALID_ARGUMENT "<prefix>.<field>: <why>".
absl::StatusOr<sim::EpisodeConfig> ResolveScenario(const v1::EpisodeOptions& scenario,
                                                   const v1::EpisodeOptions* defaults,
                                                   uint64_t request_seed, uint64_t index,
                                                   const std::string& prefix);

// The episode's options in effect (protocol::FillResolvedOptions: they
// reproduce it bit for bit), metrics and, if asked, trajectory.
void FillEpisode(const sim::EpisodeConfig& config, const EpisodeRun& run, bool with_trajectory,
                 v1::EpisodeEvaluation* out);
void FillSummary(const BatchSummary& s, v1::EvaluationSummary* out);
void FillHeightMargins(const HeightMarginResult& r, bool with_responses, v1::HeightMargins* out);

}  // namespace aeropilot::eval
