// dm_env_rpc's Tensor rules, as the transport reads settings and actions and
// writes observations. A tensor is a flat row-major payload of one element
// type plus a shape; an empty shape is a scalar (exactly one element), one
// negative dimension is inferred from the element count, and a single element
// with a non-empty shape is broadcast to it (dm_env_rpc docs/v1/overview.md).
// Every error is INVALID_ARGUMENT and starts with `field`.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <absl/status/statusor.h>

#include "dm_env_rpc/v1/dm_env_rpc.pb.h"

namespace aeropilot::dm_env_rpc {

namespace proto = ::dm_env_rpc::v1;  // the generated protocol

// The element type of the payload ("doubles", "int64s", ...; "no payload").
std::string PayloadName(const proto::Tensor& tensor);

// The number of elements the tensor stands for once its shape rules are
// applied (broadcast and inferred dimensions included).
absl::StatusOr<int64_t> ElementCount(const proto::Tensor& tensor, const std::string& field);

// The elements of a numeric tensor (any floating or integer payload) as
// doubles, broadcast to the shape.
absl::StatusOr<std::vector<double>> RealElements(const proto::Tensor& tensor,
                                                 const std::string& field);

// The one element of an integer tensor (int8s ... uint64s); negative values
// are an error ("must be >= 0").
absl::StatusOr<uint64_t> UnsignedScalar(const proto::Tensor& tensor, const std::string& field);

// The one element of a strings tensor.
absl::StatusOr<std::string> StringScalar(const proto::Tensor& tensor, const std::string& field);

// A DOUBLE scalar as an action of a scalar DOUBLE spec must be: doubles
// payload, empty shape, one element.
absl::StatusOr<double> DoubleScalar(const proto::Tensor& tensor, const std::string& field);

// A DOUBLE scalar tensor holding `value`.
proto::Tensor PackDouble(double value);

}  // namespace aeropilot::dm_env_rpc
