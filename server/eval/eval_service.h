// EvalService (proto/aeropilot/v1/eval.proto) on the synchronous gRPC API:
// each call validates its request (INVALID_ARGUMENT naming the field), runs
// the work on a few threads of its own while the handler streams Progress
// every 100 ms, and stops the work when the client cancels, the deadline
// passes or the server's shutdown cancels the call (CANCELLED /
// DEADLINE_EXCEEDED): the supervisor looks every 100 ms and a running episode
// sees its flag every control step (kStopCheckEverySteps), so the work ends
// within about 100 ms of that, however long its episodes. Checkpoints, the
// work (substeps) and trajectory bytes are bounded by the options' limits
// before any work starts (RESOURCE_EXHAUSTED naming the limit). Each policy's decisions are held
// for its own decision interval unless the request's Policy sets one.
#pragma once

#include <memory>
#include <string>

#include "absl/status/status.h"
#include "aeropilot/v1/eval.grpc.pb.h"
#include "nn/checkpoint_limits.h"
#include "server/eval/checkpoint_directory.h"
#include "server/eval/gain_policy.h"
#include "server/eval/request_convert.h"
#include "server/eval/request_limits.h"

namespace aeropilot::eval {

// |alpha| beyond this ends an evaluation episode as diverged when the
// scenario sets no alpha_limit_deg (results echo it).
inline constexpr double kDefaultAlphaLimitDeg = 90.0;

// The service edge's one translation: absl and gRPC share the canonical
// status codes, so the code maps one to one and the message is kept.
grpc::Status ToGrpcStatus(const absl::Status& status);

struct EvalServiceOptions {
  int threads_per_request = 2;
  uint32_t max_episodes = 100000;         // per Evaluate / Robustness request
  uint32_t max_trajectories = 2000;       // episodes with trajectories per request
  uint32_t max_heights = 16;
  // Where Policy.checkpoint_path may read (null: nowhere, send the bytes).
  std::shared_ptr<const CheckpointDirectory> checkpoint_dir;
  nn::CheckpointLimits checkpoint_limits;  // checkpoints sent or read by path
  RequestLimits request_limits;            // substeps and trajectory bytes
  std::shared_ptr<const GainPolicy> baseline;  // what BaselinePolicy means (may be null)
};

class EvalServiceImpl final : public v1::EvalService::Service {
 public:
  explicit EvalServiceImpl(EvalServiceOptions options) : options_(std::move(options)) {}

  grpc::Status Evaluate(grpc::ServerContext* ctx, const v1::EvaluateRequest* req,
                        grpc::ServerWriter<v1::EvaluateResponse>* writer) override;
  grpc::Status Robustness(grpc::ServerContext* ctx, const v1::RobustnessRequest* req,
                          grpc::ServerWriter<v1::RobustnessResponse>* writer) override;
  grpc::Status Margins(grpc::ServerContext* ctx, const v1::MarginsRequest* req,
                       grpc::ServerWriter<v1::MarginsResponse>* writer) override;

 private:
  absl::Status RunEvaluate(grpc::ServerContext* ctx, const v1::EvaluateRequest* req,
                           grpc::ServerWriter<v1::EvaluateResponse>* writer) const;
  absl::Status RunRobustness(grpc::ServerContext* ctx, const v1::RobustnessRequest* req,
                             grpc::ServerWriter<v1::RobustnessResponse>* writer) const;
  absl::Status RunMargins(grpc::ServerContext* ctx, const v1::MarginsRequest* req,
                          grpc::ServerWriter<v1::MarginsResponse>* writer) const;

  CheckpointSource Checkpoints() const {
    return {options_.checkpoint_dir.get(), options_.checkpoint_limits};
  }

  EvalServiceOptions options_;
};

}  // namespace aeropilot::eval
