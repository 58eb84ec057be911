// The gRPC edge of the env service: the one place an absl::Status (the error
// convention inside and between the libraries) becomes a grpc::Status. The
// canonical codes are the same numbers in both (google.rpc.Code).
#pragma once

#include <grpcpp/support/status.h>

#include "absl/status/status.h"

namespace aeropilot::env {

grpc::Status ToGrpcStatus(const absl::Status& status);

}  // namespace aeropilot::env
