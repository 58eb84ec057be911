// Every address a host name resolves to, as gRPC "ip:port" targets. Docker's
// and Kubernetes' DNS answer a service name with one A record per replica
// (compose service, headless Service); this is how the probes reach each
// replica on its own instead of whichever one a load balancer picks.
#pragma once

#include <string>
#include <vector>

#include "absl/status/statusor.h"

namespace aeropilot::deploy {

// Sorted and de-duplicated, never empty; IPv6 addresses come bracketed
// ("[::1]:50051"). A name that does not resolve fails with "<host>: <reason>":
// NOT_FOUND when DNS has no such name or no IPv4/IPv6 address for it,
// UNAVAILABLE when the resolver could not answer now (try again), UNKNOWN
// for any other getaddrinfo failure.
absl::StatusOr<std::vector<std::string>> ResolveAddresses(const std::string& host, int port);

}  // namespace aeropilot::deploy
