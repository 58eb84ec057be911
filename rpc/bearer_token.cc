#include "rpc/bearer_token.h"

#include "rpc/read_text_file.h"

namespace aeropilot::rpc {
namespace {

constexpr size_t kMinTokenLength = 16;
constexpr size_t kMaxTokenLength = 4096;

std::string_view Trim(std::string_view s) {
  const char* space = " \t\r\n";
  const size_t first = s.find_first_not_of(space);
  if (first == std::string_view::npos) return {};
  const size_t last = s.find_last_not_of(space);
  return s.substr(first, last - first + 1);
}

}  // namespace

absl::Status CheckBearerTokenShape(std::string_view token) {
  if (token.size() < kMinTokenLength || token.size() > kMaxTokenLength) {
    return absl::InvalidArgumentError(
        "the token must be " + std::to_string(kMinTokenLength) + " to " +
        std::to_string(kMaxTokenLength) + " characters long, not " + std::to_string(token.size()));
  }
  for (size_t i = 0; i < token.size(); ++i) {
    const unsigned char c = static_cast<unsigned char>(token[i]);
    if (c < 0x21 || c > 0x7e) {
      return absl::InvalidArgumentError(
          "character " + std::to_string(i) +
          " of the token is not visible ASCII (spaces and control characters are not allowed)");
    }
  }
  return absl::OkStatus();
}

absl::StatusOr<std::string> LoadBearerToken(const std::string& inline_token,
                                            const std::string& token_file) {
  if (!inline_token.empty() && !token_file.empty()) {
    return absl::InvalidArgumentError(
        "--auth-token-file: give either --auth-token or --auth-token-file, not both");
  }
  if (inline_token.empty() && token_file.empty()) return std::string();
  std::string field = "--auth-token";
  std::string candidate = inline_token;
  if (!token_file.empty()) {
    field = "--auth-token-file";
    absl::StatusOr<std::string> contents = ReadTextFile(token_file, field);
    if (!contents.ok()) return contents.status();
    candidate = std::string(Trim(*contents));
  }
  if (const absl::Status shape = CheckBearerTokenShape(candidate); !shape.ok()) {
    return absl::InvalidArgumentError(field + ": " + std::string(shape.message()));
  }
  return candidate;
}

std::string BearerHeaderValue(std::string_view token) {
  return "Bearer " + std::string(token);
}

bool ConstantTimeEquals(std::string_view a, std::string_view b) {
  // The length is not secret (the shape rules publish its range); the bytes are.
  if (a.size() != b.size()) return false;
  unsigned char diff = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    diff |= static_cast<unsigned char>(a[i]) ^ static_cast<unsigned char>(b[i]);
  }
  return diff == 0;
}

}  // namespace aeropilot::rpc
