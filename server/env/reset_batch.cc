#include "server/env/reset_batch.h"


#include "server/env/batch_errors.h"
#include "server/env/step_batch.h"
#include "server/protocol/episode_options.h"
#include "server/protocol/field_status.h"
#include "server/protocol/packed_array.h"
#include "server/sim/action_space.h"

namespace aeropilot::env {
namespace {

sim::ActionMode ModeOf(const sim::EpisodeRequest& request) {
  return request.action_mode.value_or(sim::EpisodeConfig{}.action_mode);
}

}  // namespace

absl::Status ResetBatch::Decode(const v1::ResetRequest& request, uint32_t max_batch) {
  request_ = &request;
  columnar_ = request.has_columns();
  if (columnar_) {
    if (request.episodes_size() > 0) {
      return absl::InvalidArgumentError(
          "episodes, columns: both set (a request is either per-episode items or columns)");
    }
    return DecodeColumns(request.columns(), max_batch);
  }
  const int n = request.episodes_size();
  if (n == 0) {
    return absl::InvalidArgumentError(
        "episodes: empty batch (send one item per episode; episode_id 0 creates one)");
  }
  if (static_cast<uint32_t>(n) > max_batch) return BatchTooLarge("episodes", n, max_batch);
  ids_.resize(n);
  requests_.resize(n);
  for (int i = 0; i < n; ++i) {
    const auto& item = request.episodes(i);
    ids_[i] = item.episode_id();
    absl::StatusOr<sim::EpisodeRequest> r = protocol::ToEpisodeRequest(item.options());
    if (!r.ok()) return protocol::PrefixField(RowPath(i) + ".options", r.status());
    requests_[i] = *std::move(r);
  }
  return absl::OkStatus();
}

absl::Status ResetBatch::DecodeColumns(const v1::ResetColumns& c, uint32_t max_batch) {
  if (absl::Status s = DecodeColumnIds(c.episode_ids(), max_batch,
                                       "one uint64 per episode; 0 creates one", &ids_);
      !s.ok()) {
    return s;
  }
  const size_t n = ids_.size();
  const size_t per_episode = static_cast<size_t>(c.per_episode_options_size());
  if (per_episode != 0 && per_episode != n) {
    return absl::InvalidArgumentError(
        "columns.per_episode_options: " + std::to_string(per_episode) + " entries for " +
        std::to_string(n) + " rows (send none and `options` for every row, or one per row)");
  }
  if (!c.seeds().empty()) {
    if (absl::Status s = protocol::CheckPackedShape("columns.seeds", c.seeds(), n, 1,
                                                    sizeof(uint64_t), "uint64");
        !s.ok()) {
      return s;
    }
  }
  requests_.resize(n);
  if (per_episode == 0) {
    absl::StatusOr<sim::EpisodeRequest> shared = protocol::ToEpisodeRequest(c.options());
    if (!shared.ok()) return protocol::PrefixField("columns.options", shared.status());
    for (auto& r : requests_) r = *shared;
  } else {
    for (size_t i = 0; i < n; ++i) {
      absl::StatusOr<sim::EpisodeRequest> r =
          protocol::ToEpisodeRequest(c.per_episode_options(static_cast<int>(i)));
      if (!r.ok()) {
        return protocol::PrefixField(
            protocol::ItemPath("columns.per_episode_options", static_cast<int>(i)), r.status());
      }
      requests_[i] = *std::move(r);
    }
    const sim::ActionMode first = ModeOf(requests_[0]);
    for (size_t i = 1; i < n; ++i) {
      const sim::ActionMode mode = ModeOf(requests_[i]);
      if (mode == first) continue;
      return absl::InvalidArgumentError(
          protocol::ItemPath("columns.per_episode_options", static_cast<int>(i)) +
          ".action_mode: " + ModeName(mode) + ", but row 0 is " + ModeName(first) +
          " (the rows of a columnar batch share one observation size; reset each mode in its "
          "own batch)");
    }
  }
  if (!c.seeds().empty()) {
    for (size_t i = 0; i < n; ++i) requests_[i].seed = protocol::LoadPacked<uint64_t>(c.seeds(), i);
  }
  observation_dim_ = static_cast<int>(sim::ObservationSpace(ModeOf(requests_[0])).size());
  return absl::OkStatus();
}

std::string ResetBatch::IdField(int row) const {
  if (columnar_) return protocol::ItemPath("columns.episode_ids", row);
  return protocol::ItemPath("episodes", row) + ".episode_id";
}

std::string ResetBatch::RowPath(int row) const {
  return protocol::ItemPath(columnar_ ? "columns.episode_ids" : "episodes", row);
}

}  // namespace aeropilot::env
