// One simulated user of the env server in the load test: its own connection,
// a block of live episodes stepped in fixed-size batches with one request in
// flight (the VectorEnv pattern: finished episodes are reset in place), every
// step request timed. Over a Session stream or the unary RPCs.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <grpcpp/channel.h>

#include "aeropilot/v1/env.grpc.pb.h"
#include "rpc/client_security.h"

namespace aeropilot::bench {

enum class LoadApi { kSession, kUnary };

struct LoadClientConfig {
  std::string target;
  LoadApi api = LoadApi::kSession;
  int episodes = 625;          // live episodes this client owns
  int batch = 125;             // episodes per Step request
  uint64_t seed = 1;           // episode seeds are seed * 1'000'000 + index
  std::chrono::seconds rpc_deadline{30};
  int client_index = 0;        // makes the connection distinct from the others'
  rpc::ClientSecurityOptions security;  // TLS / token, to measure their cost
};

struct LoadClientResult {
  std::vector<float> step_latency_us;  // one per Step request
  uint64_t step_requests = 0;
  uint64_t env_steps = 0;
  uint64_t episodes_reset = 0;         // auto-resets of finished episodes
  uint64_t errors = 0;
  std::string first_error;
};

class LoadClient {
 public:
  explicit LoadClient(LoadClientConfig config);
  ~LoadClient();

  // Connects (and opens the stream for kSession). False on error.
  bool Open();
  // Creates the client's episodes, `batch` per Reset request.
  bool CreateEpisodes();
  // Steps round-robin over the batches until `stop_at`.
  void StepUntil(std::chrono::steady_clock::time_point stop_at);
  // Closes every episode, then ends the stream.
  bool CloseEpisodes();

  const LoadClientResult& result() const { return result_; }

 private:
  // One request/response exchange over the configured API; an error is
  // counted (and the first one kept) and returns false.
  bool Exchange(v1::SessionRequest& request, v1::SessionResponse* response);
  bool Fail(const std::string& what);

  LoadClientConfig config_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::EnvService::Stub> stub_;
  std::unique_ptr<grpc::ClientContext> stream_context_;
  std::unique_ptr<grpc::ClientReaderWriter<v1::SessionRequest, v1::SessionResponse>> stream_;
  uint64_t next_request_id_ = 1;
  std::vector<uint64_t> episode_ids_;
  LoadClientResult result_;
};

}  // namespace aeropilot::bench
