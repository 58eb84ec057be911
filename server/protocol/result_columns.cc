#include "server/protocol/result_columns.h"

#include <array>
#include <string>

#include "server/protocol/episode_options.h"
#include "server/protocol/packed_array.h"
#include "server/sim/action_space.h"

namespace aeropilot::protocol {
namespace {

// `bytes` resized to `size` (contents overwritten row by row); its buffer.
char* Sized(std::string* bytes, size_t size) {
  bytes->resize(size);
  return bytes->data();
}

}  // namespace

ResultColumnsWriter::ResultColumnsWriter(v1::ResultColumns* out, int rows, int observation_dim,
                                         bool with_state, bool reset)
    : out_(out), observation_dim_(observation_dim) {
  out->Clear();
  const size_t n = static_cast<size_t>(rows);
  out->set_rows(static_cast<uint32_t>(rows));
  out->set_observation_dim(static_cast<uint32_t>(observation_dim));
  ids_ = Sized(out->mutable_episode_ids(), n * sizeof(uint64_t));
  observations_ = Sized(out->mutable_observations(), n * observation_dim * sizeof(double));
  rewards_ = Sized(out->mutable_rewards(), n * sizeof(double));
  terminated_ = Sized(out->mutable_terminated(), n);
  truncated_ = Sized(out->mutable_truncated(), n);
  states_ = nullptr;
  if (with_state) {
    out->set_state_dim(kStateColumns);
    states_ = Sized(out->mutable_states(), n * kStateColumns * sizeof(double));
  }
  seeds_ = nullptr;
  if (reset) {
    seeds_ = Sized(out->mutable_seeds(), n * sizeof(uint64_t));
    auto* options = out->mutable_options();
    options->Reserve(rows);
    for (int i = 0; i < rows; ++i) options->Add();
  }
}

void ResultColumnsWriter::Write(int row, uint64_t episode_id, const sim::Episode& episode,
                                const sim::StepOutcome& outcome) {
  StorePacked(ids_, row, &episode_id);
  std::array<double, sim::kMaxObservationSize> obs{};
  episode.Observe(obs);  // observation_dim_ entries: the batch has one mode
  StorePacked(observations_, static_cast<size_t>(row) * observation_dim_, obs.data(),
              observation_dim_);
  StorePacked(rewards_, row, &outcome.reward);
  terminated_[row] = outcome.terminated ? 1 : 0;
  truncated_[row] = outcome.truncated ? 1 : 0;
  if (states_ != nullptr) {
    const sim::EpisodeSnapshot s = episode.Snapshot();
    const double state[kStateColumns] = {s.t,         s.alpha,  s.q,   s.theta, s.mach,
                                         s.h,         s.delta,  s.delta_dot, s.az,
                                         s.az_ref,    s.x_i,    s.az_cmd,
                                         static_cast<double>(s.step)};
    StorePacked(states_, static_cast<size_t>(row) * kStateColumns, state, kStateColumns);
  }
}

void ResultColumnsWriter::WriteReset(int row, const sim::EpisodeRequest& request,
                                     const sim::EpisodeConfig& config) {
  StorePacked(seeds_, row, &config.seed);
  FillResolvedOptions(request, config, out_->mutable_options(row));
}

}  // namespace aeropilot::protocol
