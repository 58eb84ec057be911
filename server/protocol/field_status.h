// The one form of a field error on the wire: "<prefix>.<field>: <why>"
// (docs/bad-input.md), e.g. "episodes[2].options.substeps: 0 is outside
// [1, 1000]". Conversions report "<field>: <why>" relative to the message
// they were given; the caller that knows where that message sits in its
// request adds the path with PrefixField (only on the error path, so the
// prefix is never built for a good request).
#pragma once

#include <string>
#include <string_view>

#include "absl/status/status.h"

namespace aeropilot::protocol {

// `status` with "<prefix>." before its message; OK stays OK, an empty prefix
// leaves the message as it is. The code is kept.
absl::Status PrefixField(std::string_view prefix, const absl::Status& status);

// "<list>[<index>]", the path of one item of a repeated field.
std::string ItemPath(std::string_view list, int index);

}  // namespace aeropilot::protocol
