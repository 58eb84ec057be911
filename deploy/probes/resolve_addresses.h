// Every address a host name resolves to, as gRPC "ip:port" targets. Docker's
// and Kubernetes' DNS answer a service name with one A record per replica
// (compose service, headless Service); this is how the probes reach each
// replica on its own instead of whichever one a load balancer picks.
#pragma once

#include <string>
#include <vector>

namespace aeropilot::deploy {

// Sorted and de-duplicated; IPv6 addresses come bracketed ("[::1]:50051").
// Returns an empty list (and sets *error) when the name does not resolve.
std::vector<std::string> ResolveAddresses(const std::string& host, int port, std::string* error);

}  // namespace aeropilot::deploy
