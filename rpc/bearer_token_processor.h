// Server-side check of the bearer token on every call: a gRPC
// AuthMetadataProcessor, so a call without "authorization: Bearer <token>"
// is rejected with UNAUTHENTICATED before any service code runs.
#pragma once

#include <set>
#include <string>

#include <grpcpp/security/auth_metadata_processor.h>

namespace aeropilot::rpc {

// The grpc.health.v1 methods: left open so container and load-balancer
// probes need no secret (they learn only SERVING / NOT_SERVING).
const std::set<std::string>& HealthMethods();

class BearerTokenProcessor : public grpc::AuthMetadataProcessor {
 public:
  // `token` must be non-empty. Calls to `open_methods` (full paths such as
  // "/grpc.health.v1.Health/Check") are let through without a token.
  BearerTokenProcessor(std::string token, std::set<std::string> open_methods);

  // The check is a few byte comparisons: run it inline on the call's thread
  // rather than hopping to gRPC's blocking-processor thread.
  bool IsBlocking() const override { return false; }

  grpc::Status Process(const InputMetadata& auth_metadata, grpc::AuthContext* context,
                       OutputMetadata* consumed_auth_metadata,
                       OutputMetadata* response_metadata) override;

 private:
  const std::string token_;
  const std::set<std::string> open_methods_;
};

}  // namespace aeropilot::rpc
