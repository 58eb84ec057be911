// Command-line flags of aeropilot-train that override config-file entries.
// Each flag names one YAML path, so flags and file share one definition.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>

namespace aeropilot::trainer {

using ConfigOverrides = std::vector<std::pair<std::string, std::string>>;  // (yaml path, value)

// Registers --episodes, --seed and the table entries (--gamma, --tau, ...)
// plus the generic repeatable --set PATH=VALUE. Parsed values are appended to
// `overrides` in command-line order; apply them with ddpg::SetConfigValue.
void AddConfigFlags(CLI::App& app, ConfigOverrides* overrides);

}  // namespace aeropilot::trainer
