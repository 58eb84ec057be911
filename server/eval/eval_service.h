// EvalService (proto/aeropilot/v1/eval.proto) on the synchronous gRPC API:
// each call validates its request (INVALID_ARGUMENT naming the field), runs
// the work on a few threads of its own while the handler streams Progress
// every 100 ms, and stops the work when the client cancels or the deadline
// passes (CANCELLED / DEADLINE_EXCEEDED).
#pragma once

#include <memory>
#include <string>

#include "aeropilot/v1/eval.grpc.pb.h"
#include "server/eval/gain_policy.h"

namespace aeropilot::eval {

struct EvalServiceOptions {
  int threads_per_request = 2;
  uint32_t max_episodes = 100000;         // per Evaluate / Robustness request
  uint32_t max_trajectories = 2000;       // episodes with trajectories per request
  uint32_t max_heights = 16;
  bool allow_checkpoint_paths = false;    // Policy.checkpoint_path reads server files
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
  EvalServiceOptions options_;
};

}  // namespace aeropilot::eval
