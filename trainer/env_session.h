// One Session stream to one aeropilot-env-server: the trainer's (and the
// policy evaluator's) only view of the airframe. Requests are answered in
// order, one response per request (proto/aeropilot/v1/env.proto). A broken
// stream is reported (absl::UnavailableError, naming the target and the
// stream's final status), never retried here: the caller decides about
// backoff.
#pragma once

#include <chrono>
#include <memory>
#include <string>

#include <absl/status/status.h>
#include <grpcpp/grpcpp.h>

#include "aeropilot/v1/env.grpc.pb.h"
#include "rpc/client_security.h"

namespace aeropilot::trainer {

class EnvSession {
 public:
  // `security`: TLS / mTLS / bearer token of the connection (default plaintext).
  explicit EnvSession(std::string target, rpc::ClientSecurityOptions security = {});
  ~EnvSession();
  EnvSession(const EnvSession&) = delete;
  EnvSession& operator=(const EnvSession&) = delete;

  // Connects (waiting at most `timeout`) and opens the stream; Unavailable
  // (or the channel's error for bad security settings) if it cannot.
  absl::Status Open(std::chrono::milliseconds timeout);
  bool is_open() const { return stream_ != nullptr; }

  // Sends one request (its request_id is set here). Unavailable if the
  // stream broke (it is then closed).
  absl::Status Send(v1::SessionRequest* request);
  // Next response. Unavailable if the stream broke (it is then closed).
  // An in-band v1::Error is a successful receive; the caller inspects it.
  absl::Status Receive(v1::SessionResponse* response);
  // Send + Receive, checking the echoed id (Internal, the stream closed, if
  // it does not match). An in-band error becomes its own code and message;
  // the stream stays open.
  absl::Status Call(v1::SessionRequest* request, v1::SessionResponse* response);

  // Ends the stream (the server frees its episodes). Safe to call twice.
  void Close();

  const std::string& target() const { return target_; }

 private:
  // Ends a broken stream; its final status is part of the returned error.
  absl::Status Broken(const std::string& what, absl::StatusCode code = absl::StatusCode::kUnavailable);

  std::string target_;
  rpc::ClientSecurityOptions security_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::EnvService::Stub> stub_;
  std::unique_ptr<grpc::ClientContext> context_;
  std::unique_ptr<grpc::ClientReaderWriter<v1::SessionRequest, v1::SessionResponse>> stream_;
  uint64_t next_request_id_ = 1;
};

}  // namespace aeropilot::trainer
