// Reads small text files (PEM certificates, keys, token files) whole.
#pragma once

#include <string>

namespace aeropilot::rpc {

// Reads `path` into `contents`. On failure returns false and sets `error` to
// "<field>: cannot read '<path>': <reason>" (field: the flag that named it).
bool ReadTextFile(const std::string& path, const std::string& field, std::string* contents,
                  std::string* error);

}  // namespace aeropilot::rpc
