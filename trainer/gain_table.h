// A table of episode starts and constant gains for the actor's supervised
// pre-training (network.pretrain_table), e.g. per-episode optimal gains of
// aeropilot-gain-fit on training-distribution starts
// (tools/experiments/gain_table.py). CSV, a header then one row per start:
//   alpha0_deg,mach0,h0_m,<the action map's names in order, e.g. K_DC,...>
// Each row becomes the actor's normalised observation at the start (the gains
// mode's (alpha [rad], M, h)) and the target u = the map's inverse of the
// gains, kept inside (-1, 1) as the warm start keeps its bias.
#pragma once

#include <string>
#include <vector>

#include <absl/status/statusor.h>

#include "nn/action_map.h"
#include "nn/mlp.h"
#include "nn/observation_normaliser.h"

namespace aeropilot::trainer {

struct GainTable {
  nn::MatrixF obs;  // observation_size x rows, normalised
  nn::MatrixF u;    // action_size x rows
};

// `observation_names` are the server's (GetSpec); they must be the gains
// mode's (alpha, mach, h). Fails (InvalidArgument, "network.pretrain_table: "
// then the file and line) on an unreadable file, another header, a row that
// is not as many finite numbers as the header, or no rows.
absl::StatusOr<GainTable> ReadGainTable(const std::string& path,
                                        const std::vector<std::string>& observation_names,
                                        const nn::ObservationNormaliser& normaliser,
                                        const nn::ActionMap& map);

}  // namespace aeropilot::trainer
