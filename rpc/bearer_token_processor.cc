#include "rpc/bearer_token_processor.h"

#include <string_view>
#include <utility>

#include "rpc/bearer_token.h"

namespace aeropilot::rpc {
namespace {

std::string_view View(const grpc::string_ref& s) { return {s.data(), s.size()}; }

bool StartsWithIgnoringCase(std::string_view s, std::string_view prefix) {
  if (s.size() < prefix.size()) return false;
  for (size_t i = 0; i < prefix.size(); ++i) {
    const char a = s[i] >= 'A' && s[i] <= 'Z' ? static_cast<char>(s[i] - 'A' + 'a') : s[i];
    if (a != prefix[i]) return false;
  }
  return true;
}

}  // namespace

const std::set<std::string>& HealthMethods() {
  static const std::set<std::string> methods = {"/grpc.health.v1.Health/Check",
                                                "/grpc.health.v1.Health/Watch"};
  return methods;
}

BearerTokenProcessor::BearerTokenProcessor(std::string token, std::set<std::string> open_methods)
    : token_(std::move(token)), open_methods_(std::move(open_methods)) {}

grpc::Status BearerTokenProcessor::Process(const InputMetadata& auth_metadata,
                                           grpc::AuthContext* /*context*/,
                                           OutputMetadata* consumed_auth_metadata,
                                           OutputMetadata* /*response_metadata*/) {
  const auto path = auth_metadata.find(":path");
  if (path != auth_metadata.end() && open_methods_.count(std::string(View(path->second))) > 0) {
    return grpc::Status::OK;
  }
  const auto header = auth_metadata.find(kAuthorizationHeader);
  if (header == auth_metadata.end()) {
    return grpc::Status(grpc::StatusCode::UNAUTHENTICATED,
                        "authorization: missing (this server requires "
                        "'authorization: Bearer <token>' metadata)");
  }
  // RFC 6750: the scheme name is case-insensitive.
  constexpr std::string_view kScheme = "bearer ";
  const std::string_view value = View(header->second);
  if (!StartsWithIgnoringCase(value, kScheme) ||
      !ConstantTimeEquals(value.substr(kScheme.size()), token_)) {
    return grpc::Status(grpc::StatusCode::UNAUTHENTICATED, "authorization: invalid bearer token");
  }
  // The secret goes no further than this check: service code and logs of the
  // request metadata never see it.
  consumed_auth_metadata->insert(std::make_pair(std::string(kAuthorizationHeader),
                                                std::string(value)));
  return grpc::Status::OK;
}

}  // namespace aeropilot::rpc
