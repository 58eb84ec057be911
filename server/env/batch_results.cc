#include "server/env/batch_results.h"

#include "server/protocol/episode_options.h"
#include "server/protocol/episode_result.h"

namespace aeropilot::env {
namespace {

google::protobuf::RepeatedPtrField<v1::EpisodeResult>* SizedItems(
    google::protobuf::RepeatedPtrField<v1::EpisodeResult>* items, int n) {
  items->Reserve(n);
  for (int i = 0; i < n; ++i) items->Add();
  return items;
}

}  // namespace

StepResults::StepResults(const StepBatch& batch, v1::StepResponse* response) {
  if (batch.columnar()) {
    columns_.emplace(response->mutable_columns(), batch.size(), batch.observation_dim(),
                     batch.with_state(), /*reset=*/false);
  } else {
    items_ = SizedItems(response->mutable_results(), batch.size());
  }
}

void StepResults::Put(int row, EpisodeId id, const sim::Episode& episode,
                      const sim::StepOutcome& outcome) {
  if (columns_) {
    columns_->Write(row, id, episode, outcome);
  } else {
    protocol::FillResult(id, episode, outcome, items_->Mutable(row));
  }
}

ResetResults::ResetResults(const ResetBatch& batch, v1::ResetResponse* response) {
  if (batch.columnar()) {
    columns_.emplace(response->mutable_columns(), batch.size(), batch.observation_dim(),
                     batch.with_state(), /*reset=*/true);
  } else {
    items_ = SizedItems(response->mutable_episodes(), batch.size());
  }
}

void ResetResults::Put(int row, EpisodeId id, const sim::Episode& episode,
                       const sim::EpisodeRequest& request, const sim::EpisodeConfig& config) {
  if (columns_) {
    columns_->Write(row, id, episode, sim::StepOutcome{});
    columns_->WriteReset(row, request, config);
    return;
  }
  v1::EpisodeResult* r = items_->Mutable(row);
  protocol::FillResult(id, episode, sim::StepOutcome{}, r);
  r->set_seed(config.seed);
  protocol::FillResolvedOptions(request, config, r->mutable_options());
}

}  // namespace aeropilot::env
