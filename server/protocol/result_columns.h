// sim outcomes -> ResultColumns (aeropilot.v1), the columnar form of what
// FillResult writes into one EpisodeResult: row i of every array is the
// same episode. The arrays are sized once for the whole batch and each row is
// written in place, so a batch costs a few buffers, never one per episode.
#pragma once

#include <cstdint>

#include "aeropilot/v1/env.pb.h"
#include "server/sim/episode.h"
#include "server/sim/episode_config.h"
#include "server/sim/options.h"

namespace aeropilot::protocol {

// ResultColumns.states: State's fields 1..13 in field order (step as a double).
inline constexpr int kStateColumns = 13;

class ResultColumnsWriter {
 public:
  // Clears `out` and sizes it for `rows` rows with `observation_dim`
  // observation entries each (every row must observe that many); states when
  // `with_state`, seeds and options when `reset`. `out` must outlive this.
  ResultColumnsWriter(v1::ResultColumns* out, int rows, int observation_dim, bool with_state,
                      bool reset);

  // Row `row`: id, observation and (if asked for) state of `episode`, reward
  // and flags of `outcome` (a reset is the outcome {}). Rows are disjoint:
  // distinct rows may be written from different threads at once.
  void Write(int row, uint64_t episode_id, const sim::Episode& episode,
             const sim::StepOutcome& outcome);
  // Reset rows only, besides Write: the seed and the options in effect
  // (FillResolvedOptions of `request` resolved to `config`).
  void WriteReset(int row, const sim::EpisodeRequest& request, const sim::EpisodeConfig& config);

 private:
  v1::ResultColumns* out_;
  int observation_dim_;
  char* ids_;
  char* observations_;
  char* rewards_;
  char* terminated_;
  char* truncated_;
  char* states_;  // nullptr without states
  char* seeds_;   // nullptr unless reset
};

}  // namespace aeropilot::protocol
