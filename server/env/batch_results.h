// Where the row loops of EnvCore::Step and EnvCore::Reset write their
// outcomes: one EpisodeResult per row for a per-episode request, the packed
// ResultColumns for a columnar one (the reply comes in the form of the
// request). The response is sized for the whole batch up front; Put writes
// one row in place and may be called for distinct rows from several threads
// at once (the thread pool's chunks).
#pragma once

#include <optional>

#include "aeropilot/v1/env.pb.h"
#include "server/env/episode_registry.h"
#include "server/env/reset_batch.h"
#include "server/env/step_batch.h"
#include "server/protocol/result_columns.h"
#include "server/sim/episode.h"

namespace aeropilot::env {

class StepResults {
 public:
  StepResults(const StepBatch& batch, v1::StepResponse* response);
  void Put(int row, EpisodeId id, const sim::Episode& episode, const sim::StepOutcome& outcome);

 private:
  google::protobuf::RepeatedPtrField<v1::EpisodeResult>* items_ = nullptr;
  std::optional<protocol::ResultColumnsWriter> columns_;
};

class ResetResults {
 public:
  ResetResults(const ResetBatch& batch, v1::ResetResponse* response);
  // Row `row` after episode.Reset(config), config resolved from `request`.
  void Put(int row, EpisodeId id, const sim::Episode& episode, const sim::EpisodeRequest& request,
           const sim::EpisodeConfig& config);

 private:
  google::protobuf::RepeatedPtrField<v1::EpisodeResult>* items_ = nullptr;
  std::optional<protocol::ResultColumnsWriter> columns_;
};

}  // namespace aeropilot::env
