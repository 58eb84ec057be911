// Reads small text files (PEM certificates, keys, token files) whole.
#pragma once

#include <string>

#include "absl/status/statusor.h"

namespace aeropilot::rpc {

// The contents of `path`. On failure an error naming the flag that named the
// file (`field`): "<field>: cannot read '<path>': <reason>", NOT_FOUND when it
// does not exist, PERMISSION_DENIED when it may not be read, else
// INVALID_ARGUMENT (the setting names something that is not a readable file).
absl::StatusOr<std::string> ReadTextFile(const std::string& path, const std::string& field);

}  // namespace aeropilot::rpc
