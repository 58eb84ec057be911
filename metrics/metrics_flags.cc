#include "metrics/metrics_flags.h"

namespace aeropilot::metrics {

void AddMetricsFlags(CLI::App& app, std::string* metrics_address) {
  app.add_option("--metrics-address", *metrics_address,
                 "IPV4:PORT or [IPV6]:PORT to serve Prometheus metrics on at /metrics (port 0 "
                 "picks a free one; docs/operations.md); off when not given");
}

}  // namespace aeropilot::metrics
