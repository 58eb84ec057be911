#include "server/env/step_batch.h"

#include <cmath>
#include <cstdio>
#include <cstring>

#include "server/env/batch_errors.h"
#include "server/protocol/field_status.h"
#include "server/protocol/packed_array.h"
#include "server/sim/action_space.h"

namespace aeropilot::env {
namespace {

constexpr sim::ActionMode kModes[] = {sim::ActionMode::kGains, sim::ActionMode::kFin};

// A cheap pre-check on the hot path: the right length and finite entries
// certainly pass sim::ValidateAction (the one definition of a valid action,
// which builds its message with a stream and is called for anything else).
bool PlainlyValidAction(sim::ActionMode mode, std::span<const double> action) {
  if (action.size() != sim::ActionSpace(mode).size()) return false;
  for (double a : action) {
    if (!std::isfinite(a)) return false;
  }
  return true;
}

std::string Actions(size_t n) { return std::to_string(n) + (n == 1 ? " action" : " actions"); }

// The action sizes of the modes, for messages: "4 (gains) or 1 (fin)".
std::string ActionSizes() {
  std::string s;
  for (sim::ActionMode m : kModes) {
    if (!s.empty()) s += " or ";
    s += std::to_string(sim::ActionSpace(m).size()) + " (" + ModeName(m) + ")";
  }
  return s;
}

}  // namespace

bool ModeOfActionSize(size_t size, sim::ActionMode* mode) {
  for (sim::ActionMode m : kModes) {
    if (sim::ActionSpace(m).size() == size) {
      *mode = m;
      return true;
    }
  }
  return false;
}

const char* ModeName(sim::ActionMode mode) {
  return mode == sim::ActionMode::kFin ? "fin" : "gains";
}

absl::Status StepBatch::Decode(const v1::StepRequest& request, uint32_t max_batch) {
  request_ = &request;
  columnar_ = request.has_columns();
  if (!columnar_) {
    rows_ = request.steps_size();
    if (rows_ == 0) {
      return absl::InvalidArgumentError(
          "steps: empty batch (send at least one episode_id and action)");
    }
    if (static_cast<uint32_t>(rows_) > max_batch) return BatchTooLarge("steps", rows_, max_batch);
    return absl::OkStatus();
  }
  if (request.steps_size() > 0) {
    return absl::InvalidArgumentError(
        "steps, columns: both set (a request is either per-episode items or columns)");
  }
  const v1::StepColumns& c = request.columns();
  if (absl::Status s = DecodeColumnIds(c.episode_ids(), max_batch,
                                       "send at least one uint64 id and its action row", &ids_);
      !s.ok()) {
    return s;
  }
  const size_t n = ids_.size();
  rows_ = static_cast<int>(n);
  sim::ActionMode mode;
  if (!ModeOfActionSize(c.action_dim(), &mode)) {
    return absl::InvalidArgumentError("columns.action_dim: " + std::to_string(c.action_dim()) +
                                      " is not an action size (" + ActionSizes() + ")");
  }
  action_dim_ = c.action_dim();
  observation_dim_ = static_cast<int>(sim::ObservationSpace(mode).size());
  if (absl::Status s = protocol::CheckPackedShape("columns.actions", c.actions(), n, action_dim_,
                                                  sizeof(double), "float64");
      !s.ok()) {
    return s;
  }
  actions_.resize(n * action_dim_);
  std::memcpy(actions_.data(), c.actions().data(), actions_.size() * sizeof(double));
  // The per-episode rule (sim::ValidateAction): every entry finite.
  for (size_t k = 0; k < actions_.size(); ++k) {
    if (std::isfinite(actions_[k])) continue;
    const size_t row = k / action_dim_, column = k % action_dim_;
    char value[32];
    std::snprintf(value, sizeof value, "%g", actions_[k]);
    return absl::InvalidArgumentError("columns.actions[" + std::to_string(row) + "][" +
                                      std::to_string(column) + "]: " + value +
                                      " is not finite (" + sim::ActionSpace(mode)[column].name +
                                      "; every action entry must be finite)");
  }
  return absl::OkStatus();
}

std::string StepBatch::IdField(int row) const {
  if (columnar_) return protocol::ItemPath("columns.episode_ids", row);
  return protocol::ItemPath("steps", row) + ".episode_id";
}

std::string StepBatch::RowPath(int row) const {
  return protocol::ItemPath(columnar_ ? "columns.episode_ids" : "steps", row);
}

absl::Status StepBatch::CheckAction(int row, sim::ActionMode mode) const {
  if (columnar_) {
    const size_t wanted = sim::ActionSpace(mode).size();
    if (wanted == action_dim_) return absl::OkStatus();
    return absl::InvalidArgumentError(IdField(row) + ": episode " + std::to_string(id(row)) +
                                      " is " + ModeName(mode) + "-mode (" + Actions(wanted) +
                                      "), batch action_dim " + std::to_string(action_dim_));
  }
  const std::span<const double> a = action(row);
  if (PlainlyValidAction(mode, a)) return absl::OkStatus();
  return protocol::PrefixField(RowPath(row), sim::ValidateAction(mode, a));
}

}  // namespace aeropilot::env
