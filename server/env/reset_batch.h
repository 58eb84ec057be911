// A Reset request as rows "row i: episode id (0: create), episode request",
// whichever wire form it came in (per-episode `episodes` items or `columns`,
// env.proto), so that one validation and one reset loop (EnvCore::Reset)
// serve both. Options are converted and checked here (protocol::
// ToEpisodeRequest: the sim's table); buffers are kept by this object
// (thread-local in EnvCore) and reused. The request must outlive the batch's
// use.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "aeropilot/v1/env.pb.h"
#include "server/env/episode_registry.h"
#include "server/sim/options.h"

namespace aeropilot::env {

class ResetBatch {
 public:
  // Reads `request`. Checks what needs no episode, in this order: one form
  // only (INVALID_ARGUMENT "episodes, columns: both set ..."), not empty
  // (INVALID_ARGUMENT), at most `max_batch` rows (RESOURCE_EXHAUSTED); for
  // columns the shapes (ids a whole number of uint64, per_episode_options
  // none or one per row, seeds none or one uint64 per row); then every
  // row's options (INVALID_ARGUMENT "episodes[1].options.substeps: ...",
  // "columns.options.substeps: ...", "columns.per_episode_options[1].
  // substeps: ..."); for columns finally one action mode for the whole batch
  // (its rows share one observation size).
  absl::Status Decode(const v1::ResetRequest& request, uint32_t max_batch);

  int size() const { return static_cast<int>(ids_.size()); }
  bool columnar() const { return columnar_; }
  bool with_state() const { return columnar_ && request_->columns().with_state(); }
  // Columns: the observation size of every row.
  int observation_dim() const { return observation_dim_; }

  EpisodeId id(int row) const { return ids_[row]; }
  // Row's options as a valid sim request (columns: the seeds column applied).
  const sim::EpisodeRequest& request(int row) const { return requests_[row]; }

  // The field naming row's id ("episodes[3].episode_id",
  // "columns.episode_ids[3]") and the row ("episodes[3]", ...) in errors.
  std::string IdField(int row) const;
  std::string RowPath(int row) const;
  const char* ListPath() const { return columnar_ ? "columns.episode_ids" : "episodes"; }

 private:
  absl::Status DecodeColumns(const v1::ResetColumns& columns, uint32_t max_batch);

  const v1::ResetRequest* request_ = nullptr;
  bool columnar_ = false;
  int observation_dim_ = 0;
  std::vector<EpisodeId> ids_;
  std::vector<sim::EpisodeRequest> requests_;
};

}  // namespace aeropilot::env
