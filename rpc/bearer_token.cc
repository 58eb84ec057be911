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

std::string CheckBearerTokenShape(std::string_view token) {
  if (token.size() < kMinTokenLength || token.size() > kMaxTokenLength) {
    return "the token must be " + std::to_string(kMinTokenLength) + " to " +
           std::to_string(kMaxTokenLength) + " characters long, not " +
           std::to_string(token.size());
  }
  for (size_t i = 0; i < token.size(); ++i) {
    const unsigned char c = static_cast<unsigned char>(token[i]);
    if (c < 0x21 || c > 0x7e) {
      return "character " + std::to_string(i) +
             " of the token is not visible ASCII (spaces and control characters are not allowed)";
    }
  }
  return {};
}

bool LoadBearerToken(const std::string& inline_token, const std::string& token_file,
                     std::string* token, std::string* error) {
  if (!inline_token.empty() && !token_file.empty()) {
    *error = "--auth-token-file: give either --auth-token or --auth-token-file, not both";
    return false;
  }
  if (inline_token.empty() && token_file.empty()) {
    token->clear();
    return true;
  }
  std::string field = "--auth-token";
  std::string candidate = inline_token;
  if (!token_file.empty()) {
    field = "--auth-token-file";
    std::string contents;
    if (!ReadTextFile(token_file, field, &contents, error)) return false;
    candidate = std::string(Trim(contents));
  }
  const std::string why = CheckBearerTokenShape(candidate);
  if (!why.empty()) {
    *error = field + ": " + why;
    return false;
  }
  *token = std::move(candidate);
  return true;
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
