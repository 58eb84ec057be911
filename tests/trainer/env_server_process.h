// Test helper: a real aeropilot-env-server child process on a free loopback
// port (or a given address), stopped with SIGTERM (or any signal) on demand.
#pragma once

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <regex>
#include <string>

namespace aeropilot::trainer {

class EnvServerProcess {
 public:
  // address() is empty if the server did not start.
  explicit EnvServerProcess(const std::string& address = "127.0.0.1:0") {
    const std::string bin = std::string(AEROPILOT_BINARY_DIR) + "/bin/aeropilot-env-server";
    int out[2];
    if (pipe(out) != 0) return;
    pid_ = fork();
    if (pid_ == 0) {
      dup2(out[1], STDOUT_FILENO);
      close(out[0]);
      execl(bin.c_str(), bin.c_str(), "--address", address.c_str(), static_cast<char*>(nullptr));
      _exit(127);
    }
    close(out[1]);
    file_ = fdopen(out[0], "r");
    char line[256];
    std::smatch m;
    while (file_ != nullptr && std::fgets(line, sizeof line, file_) != nullptr) {
      const std::string s(line);
      if (std::regex_search(s, m, std::regex("listening on (\\S+)"))) {
        address_ = m[1];
        break;
      }
    }
    // The pipe stays open (unread) until the child exits.
  }
  EnvServerProcess(const EnvServerProcess&) = delete;
  EnvServerProcess& operator=(const EnvServerProcess&) = delete;
  ~EnvServerProcess() {
    Stop();
    if (file_ != nullptr) fclose(file_);
  }
  // SIGTERM: clean shutdown; SIGKILL: a crashed or vanished server.
  void Stop(int signal = SIGTERM) {
    if (pid_ > 0) {
      kill(pid_, signal);
      waitpid(pid_, nullptr, 0);
      pid_ = -1;
    }
  }
  const std::string& address() const { return address_; }

 private:
  pid_t pid_ = -1;
  std::string address_;
  FILE* file_ = nullptr;
};

}  // namespace aeropilot::trainer
