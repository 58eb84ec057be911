// The shared-secret bearer token of the aeropilot servers: where it comes from
// (a flag or a file), what a usable token looks like, and how it travels
// ("authorization: Bearer <token>" request metadata, RFC 6750).
#pragma once

#include <string>
#include <string_view>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace aeropilot::rpc {

inline constexpr const char* kAuthorizationHeader = "authorization";

// Resolves the token from --auth-token (`inline_token`) or --auth-token-file
// (`token_file`; surrounding whitespace, e.g. the trailing newline, is
// dropped). At most one may be set; neither set gives an empty token (no
// authentication). Fails with a message naming the flag: INVALID_ARGUMENT
// when both are set or the token is not 16-4096 visible ASCII characters (no
// spaces: it must fit an HTTP header value unchanged), ReadTextFile's error
// when the file cannot be read.
absl::StatusOr<std::string> LoadBearerToken(const std::string& inline_token,
                                            const std::string& token_file);

// OK if `token` is usable, else INVALID_ARGUMENT saying why (without the flag
// name, which the caller knows).
absl::Status CheckBearerTokenShape(std::string_view token);

// "Bearer <token>".
std::string BearerHeaderValue(std::string_view token);

// Compares in time independent of where the strings first differ, so the
// response time does not leak the token prefix by prefix.
bool ConstantTimeEquals(std::string_view a, std::string_view b);

}  // namespace aeropilot::rpc
