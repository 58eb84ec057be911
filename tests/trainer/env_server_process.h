// Test helper: a real aeropilot-env-server child process on a free loopback
// port (or a given address, e.g. to restart one on its old port), stopped
// with SIGTERM (or any signal) on demand.
#pragma once

#include <signal.h>

#include <chrono>
#include <memory>
#include <regex>
#include <string>

#include "tests/env/server_process.h"

namespace aeropilot::trainer {

class EnvServerProcess {
 public:
  // address() is empty if the server did not start.
  explicit EnvServerProcess(const std::string& address = "127.0.0.1:0")
      : process_(std::make_unique<testing::ServerProcess>(
            "aeropilot-env-server", std::vector<std::string>{"--address", address})),
        address_(process_->ListeningAddress(std::regex("^listening on (\\S+)$"))) {}
  ~EnvServerProcess() { Stop(); }
  // SIGTERM: clean shutdown; SIGKILL: a crashed or vanished server.
  void Stop(int signal = SIGTERM) {
    if (stopped_) return;
    process_->Signal(signal);
    process_->Wait(std::chrono::seconds(30));
    stopped_ = true;
  }
  const std::string& address() const { return address_; }

 private:
  std::unique_ptr<testing::ServerProcess> process_;
  std::string address_;
  bool stopped_ = false;
};

}  // namespace aeropilot::trainer
