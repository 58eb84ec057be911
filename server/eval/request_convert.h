// Conversions between the EvalService protocol and the evaluation core, with
// the validation that names the offending field ("policy.constant_gains.k_g:
// must be finite", "scenarios[3].substeps: 0 is outside [1, 1000]").
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "aeropilot/v1/eval.pb.h"
#include "server/eval/batch.h"
#include "server/eval/gain_policy.h"
#include "server/eval/margins.h"
#include "server/sim/options.h"

namespace aeropilot::eval {

// Policy message -> GainPolicy. `baseline` is what BaselinePolicy means.
// On bad input returns nullptr and sets *error to "<field>: <why>".
// `allow_paths`: whether checkpoint_path may be read on this server.
std::shared_ptr<const GainPolicy> MakePolicy(const v1::Policy& p,
                                             std::shared_ptr<const GainPolicy> baseline,
                                             bool allow_paths, std::string* error);

// One scenario (defaults merged under it) -> resolved config; the item's
// seed is SeedFor(request_seed, index) when the scenario leaves it unset.
// Only gains mode is accepted. Returns "" or "<prefix>.<field>: <why>".
std::string ResolveScenario(const v1::EpisodeOptions& scenario, const v1::EpisodeOptions* defaults,
                            uint64_t request_seed, uint64_t index, const std::string& prefix,
                            sim::EpisodeConfig* out);

// The options in effect, every field set.
void FillResolvedOptions(const sim::EpisodeConfig& c, v1::EpisodeOptions* out);
void FillEpisode(const sim::EpisodeConfig& config, const EpisodeRun& run, bool with_trajectory,
                 v1::EpisodeEvaluation* out);
void FillSummary(const BatchSummary& s, v1::EvaluationSummary* out);
void FillHeightMargins(const HeightMarginResult& r, bool with_responses, v1::HeightMargins* out);

}  // namespace aeropilot::eval
