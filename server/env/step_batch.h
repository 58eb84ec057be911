// A Step request as rows "row i: episode id, action", whichever wire form it
// came in (per-episode `steps` items or `columns`, env.proto), so that one
// validation and one stepping loop (EnvCore::Step) serve both. The item form
// is read in place from the request; the columnar form is decoded once into
// buffers this object keeps (thread-local in EnvCore: no allocation per
// request once warm, none per episode ever). The request must outlive the
// batch's use.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "aeropilot/v1/env.pb.h"
#include "server/env/episode_registry.h"
#include "server/sim/episode_config.h"

namespace aeropilot::env {

class StepBatch {
 public:
  // Reads `request`. Checks what needs no episode, in this order: one form
  // only (both set: INVALID_ARGUMENT "steps, columns: ..."), not empty
  // (INVALID_ARGUMENT), at most `max_batch` rows (RESOURCE_EXHAUSTED); for
  // columns also the shapes (ids a whole number of uint64; action_dim an
  // action size; actions rows x action_dim float64) and every action entry
  // finite ("columns.actions[3][1]: nan is not finite ..."), all
  // INVALID_ARGUMENT.
  absl::Status Decode(const v1::StepRequest& request, uint32_t max_batch);

  int size() const { return rows_; }
  bool columnar() const { return columnar_; }
  bool with_state() const { return columnar_ && request_->columns().with_state(); }
  // Columns: the observation size of every row (that of action_dim's mode).
  int observation_dim() const { return observation_dim_; }

  EpisodeId id(int row) const {
    return columnar_ ? ids_[row] : request_->steps(row).episode_id();
  }
  std::span<const double> action(int row) const {
    if (columnar_) return {actions_.data() + static_cast<size_t>(row) * action_dim_, action_dim_};
    const auto& a = request_->steps(row).action();
    return {a.data(), static_cast<size_t>(a.size())};
  }

  // The field naming row's id ("steps[3].episode_id", "columns.episode_ids[3]")
  // and the row itself ("steps[3]", "columns.episode_ids[3]") in errors.
  std::string IdField(int row) const;
  std::string RowPath(int row) const;
  // The list's path for batch-level errors ("steps", "columns.episode_ids").
  const char* ListPath() const { return columnar_ ? "columns.episode_ids" : "steps"; }

  // OK if row's action suits its episode, of action mode `mode`: items by
  // sim::ValidateAction ("steps[1].action: expected 4 values ..."); columns
  // by the batch's action_dim being the mode's ("columns.episode_ids[2]:
  // episode 17 is fin-mode (1 action), batch action_dim 4"). INVALID_ARGUMENT.
  absl::Status CheckAction(int row, sim::ActionMode mode) const;

 private:
  const v1::StepRequest* request_ = nullptr;
  bool columnar_ = false;
  int rows_ = 0;
  size_t action_dim_ = 0;
  int observation_dim_ = 0;
  std::vector<EpisodeId> ids_;    // columns only
  std::vector<double> actions_;   // columns only: rows x action_dim, row-major
};

// The action mode whose actions have `size` entries (4: gains, 1: fin);
// false if none.
bool ModeOfActionSize(size_t size, sim::ActionMode* mode);
// "gains" or "fin", for messages.
const char* ModeName(sim::ActionMode mode);

}  // namespace aeropilot::env
