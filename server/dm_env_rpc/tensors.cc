#include "server/dm_env_rpc/tensors.h"

#include <absl/status/status.h>
#include <absl/strings/str_cat.h>
#include <absl/strings/str_join.h>
#include <absl/strings/string_view.h>

namespace aeropilot::dm_env_rpc {
namespace {

absl::Status Invalid(const std::string& field, absl::string_view why) {
  return absl::InvalidArgumentError(absl::StrCat(field, ": ", why));
}

int64_t PayloadSize(const proto::Tensor& t) {
  switch (t.payload_case()) {
    case proto::Tensor::kFloats: return t.floats().array_size();
    case proto::Tensor::kDoubles: return t.doubles().array_size();
    case proto::Tensor::kInt8S: return static_cast<int64_t>(t.int8s().array().size());
    case proto::Tensor::kInt32S: return t.int32s().array_size();
    case proto::Tensor::kInt64S: return t.int64s().array_size();
    case proto::Tensor::kUint8S: return static_cast<int64_t>(t.uint8s().array().size());
    case proto::Tensor::kUint32S: return t.uint32s().array_size();
    case proto::Tensor::kUint64S: return t.uint64s().array_size();
    case proto::Tensor::kBools: return t.bools().array_size();
    case proto::Tensor::kStrings: return t.strings().array_size();
    case proto::Tensor::kProtos: return t.protos().array_size();
    case proto::Tensor::PAYLOAD_NOT_SET: return 0;
  }
  return 0;
}

std::string ShapeText(const proto::Tensor& t) {
  return absl::StrCat("[", absl::StrJoin(t.shape(), ", "), "]");
}

bool IsSignedInteger(const proto::Tensor& t) {
  return t.payload_case() == proto::Tensor::kInt8S || t.payload_case() == proto::Tensor::kInt32S ||
         t.payload_case() == proto::Tensor::kInt64S;
}

bool IsUnsignedInteger(const proto::Tensor& t) {
  return t.payload_case() == proto::Tensor::kUint8S ||
         t.payload_case() == proto::Tensor::kUint32S ||
         t.payload_case() == proto::Tensor::kUint64S;
}

// Element i of a signed integer payload.
int64_t SignedAt(const proto::Tensor& t, int i) {
  switch (t.payload_case()) {
    case proto::Tensor::kInt8S: return static_cast<int8_t>(t.int8s().array()[i]);
    case proto::Tensor::kInt32S: return t.int32s().array(i);
    default: return t.int64s().array(i);
  }
}

// Element i of an unsigned integer payload.
uint64_t UnsignedAt(const proto::Tensor& t, int i) {
  switch (t.payload_case()) {
    case proto::Tensor::kUint8S: return static_cast<uint8_t>(t.uint8s().array()[i]);
    case proto::Tensor::kUint32S: return t.uint32s().array(i);
    default: return t.uint64s().array(i);
  }
}

// An error unless the tensor stands for exactly one element.
absl::Status RequireOne(const proto::Tensor& t, const std::string& field) {
  const absl::StatusOr<int64_t> count = ElementCount(t, field);
  if (!count.ok()) return count.status();
  if (*count != 1) return Invalid(field, absl::StrCat("expected one value, got ", *count));
  return absl::OkStatus();
}

}  // namespace

std::string PayloadName(const proto::Tensor& t) {
  if (t.payload_case() == proto::Tensor::PAYLOAD_NOT_SET) return "no payload";
  return proto::Tensor::descriptor()->FindFieldByNumber(t.payload_case())->name();
}

absl::StatusOr<int64_t> ElementCount(const proto::Tensor& t, const std::string& field) {
  const int64_t n = PayloadSize(t);
  if (t.shape().empty()) {
    if (n != 1) {
      return Invalid(field, absl::StrCat("a scalar (shape []) holds exactly 1 element, the ",
                                         PayloadName(t), " payload has ", n));
    }
    return 1;
  }
  int variable = 0;
  int64_t fixed = 1, broadcast = 1;
  for (int dim : t.shape()) {
    if (dim < 0) {
      ++variable;
    } else {
      fixed *= dim;
    }
    broadcast *= dim < 1 ? 1 : dim;
  }
  if (variable > 1) {
    return Invalid(field, absl::StrCat("shape ", ShapeText(t),
                                       ": at most one dimension may be variable (negative)"));
  }
  if (n == 1) return broadcast;  // a lone element fills the shape
  if (variable == 1 ? (fixed == 0 ? n != 0 : n % fixed != 0) : n != fixed) {
    return Invalid(field, absl::StrCat("shape ", ShapeText(t), " does not fit the ", n,
                                       " elements of the ", PayloadName(t), " payload"));
  }
  return n;
}

absl::StatusOr<std::vector<double>> RealElements(const proto::Tensor& t,
                                                 const std::string& field) {
  const absl::StatusOr<int64_t> count = ElementCount(t, field);
  if (!count.ok()) return count.status();
  const int n = static_cast<int>(PayloadSize(t));
  std::vector<double> values;
  values.reserve(n);
  for (int i = 0; i < n; ++i) {
    switch (t.payload_case()) {
      case proto::Tensor::kFloats: values.push_back(t.floats().array(i)); break;
      case proto::Tensor::kDoubles: values.push_back(t.doubles().array(i)); break;
      default:
        if (IsSignedInteger(t)) {
          values.push_back(static_cast<double>(SignedAt(t, i)));
        } else if (IsUnsignedInteger(t)) {
          values.push_back(static_cast<double>(UnsignedAt(t, i)));
        } else {
          return Invalid(field, absl::StrCat("expected numbers, got a ", PayloadName(t),
                                             " tensor"));
        }
    }
  }
  if (n == 1 && *count != 1) values.assign(*count, values[0]);
  return values;
}

absl::StatusOr<uint64_t> UnsignedScalar(const proto::Tensor& t, const std::string& field) {
  if (!IsSignedInteger(t) && !IsUnsignedInteger(t)) {
    return Invalid(field, absl::StrCat("expected an integer, got a ", PayloadName(t), " tensor"));
  }
  if (absl::Status one = RequireOne(t, field); !one.ok()) return one;
  if (IsUnsignedInteger(t)) return UnsignedAt(t, 0);
  const int64_t v = SignedAt(t, 0);
  if (v < 0) return Invalid(field, absl::StrCat("must be >= 0, got ", v));
  return static_cast<uint64_t>(v);
}

absl::StatusOr<std::string> StringScalar(const proto::Tensor& t, const std::string& field) {
  if (t.payload_case() != proto::Tensor::kStrings) {
    return Invalid(field, absl::StrCat("expected a string, got a ", PayloadName(t), " tensor"));
  }
  if (absl::Status one = RequireOne(t, field); !one.ok()) return one;
  return t.strings().array(0);
}

absl::StatusOr<double> DoubleScalar(const proto::Tensor& t, const std::string& field) {
  if (t.payload_case() != proto::Tensor::kDoubles) {
    return Invalid(field, absl::StrCat("expected dtype DOUBLE (a doubles payload), got ",
                                       PayloadName(t)));
  }
  if (!t.shape().empty()) {
    return Invalid(field, absl::StrCat("shape ", ShapeText(t), ", expected a scalar (shape [])"));
  }
  if (absl::Status one = RequireOne(t, field); !one.ok()) return one;
  return t.doubles().array(0);
}

proto::Tensor PackDouble(double value) {
  proto::Tensor t;
  t.mutable_doubles()->add_array(value);
  return t;
}

}  // namespace aeropilot::dm_env_rpc
