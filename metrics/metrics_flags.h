// The --metrics-address flag of the servers (aeropilot-env-server,
// aeropilot-eval-server): where MetricsEndpoint serves /metrics; empty (the
// flag not given) leaves metrics off.
#pragma once

#include <string>

#include <CLI/CLI.hpp>

namespace aeropilot::metrics {

void AddMetricsFlags(CLI::App& app, std::string* metrics_address);

}  // namespace aeropilot::metrics
