#include "rpc/shutdown_flags.h"

#include <cmath>

#include <CLI/CLI.hpp>

namespace aeropilot::rpc {

namespace {
std::chrono::milliseconds Millis(double seconds) {
  return std::chrono::milliseconds(static_cast<long>(std::llround(seconds * 1000)));
}
}  // namespace

std::chrono::milliseconds ShutdownOptions::drain() const { return Millis(drain_s); }
std::chrono::milliseconds ShutdownOptions::grace() const { return Millis(grace_s); }

void AddShutdownFlags(CLI::App& app, ShutdownOptions* options) {
  app.add_option("--drain-s", options->drain_s,
                 "On SIGINT/SIGTERM, seconds between health NOT_SERVING and the shutdown")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 3600.0));
  app.add_option("--shutdown-grace-s", options->grace_s,
                 "Seconds running calls (streams, evaluations) may take to finish at shutdown "
                 "before they are cancelled")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 3600.0));
}

}  // namespace aeropilot::rpc
