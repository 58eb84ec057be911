// A plain HTTP/1.0 GET for the metrics tests (the /metrics endpoint, the
// Prometheus HTTP API): one connection per request, read to EOF, no chunked
// bodies (an HTTP/1.0 request gets none).
#pragma once

#include <string>

#include "absl/status/statusor.h"

namespace aeropilot::testing {

struct HttpResponse {
  int status = 0;
  std::string content_type;
  std::string body;
};

// `host_port` is "IPV4:PORT"; `target` the path and query ("/metrics").
absl::StatusOr<HttpResponse> HttpGet(const std::string& host_port, const std::string& target);

// "%XX" escapes for a query-string value.
std::string UrlEncode(const std::string& s);

// A TCP port free on 127.0.0.1 now (bound to port 0, then released): for a
// server that cannot report the port it bound, like Prometheus.
int FreeLoopbackPort();

}  // namespace aeropilot::testing
