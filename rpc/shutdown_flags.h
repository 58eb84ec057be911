// The shutdown flags of both servers, the same names and meaning in each:
// on SIGINT/SIGTERM health turns NOT_SERVING, --drain-s passes (so load
// balancers stop sending), then running calls get --shutdown-grace-s to
// finish before they are cancelled.
#pragma once

#include <chrono>

#include <CLI/App.hpp>

namespace aeropilot::rpc {

struct ShutdownOptions {
  double drain_s = 0.0;  // health NOT_SERVING -> shutdown starts
  double grace_s = 5.0;  // shutdown starts -> running calls are cancelled

  std::chrono::milliseconds drain() const;
  std::chrono::milliseconds grace() const;
};

// --drain-s and --shutdown-grace-s, each in [0, 3600].
void AddShutdownFlags(CLI::App& app, ShutdownOptions* options);

}  // namespace aeropilot::rpc
