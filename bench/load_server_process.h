// The env server under load, as a child process of the load driver: started
// from its binary, its bound address read from the "listening on HOST:PORT"
// line, its memory read from /proc/PID/status, stopped with SIGTERM. The child
// dies with the driver (PR_SET_PDEATHSIG), so an aborted run leaves nothing.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <string>
#include <vector>

#include "absl/status/status.h"

namespace aeropilot::bench {

class ServerProcess {
 public:
  ServerProcess() = default;
  ~ServerProcess();  // SIGKILLs a server still running
  ServerProcess(const ServerProcess&) = delete;
  ServerProcess& operator=(const ServerProcess&) = delete;

  // Runs `binary args...` with stderr to `log_path` and waits up to `timeout`
  // for its "listening on" line. INTERNAL when the process cannot be made
  // (pipe, fork), DEADLINE_EXCEEDED (the server then stopped) when the line
  // does not come in time or the server exits first.
  absl::Status Start(const std::string& binary, const std::vector<std::string>& args,
                     const std::string& log_path, std::chrono::seconds timeout);

  const std::string& address() const { return address_; }
  pid_t pid() const { return pid_; }

  // VmRSS / VmHWM of the server in KiB; -1 if unreadable.
  long RssKib() const { return StatusField("VmRSS:"); }
  long PeakRssKib() const { return StatusField("VmHWM:"); }

  // SIGTERM, then waits up to `grace` (SIGKILL after). Returns the exit
  // code, 128 + signal if it was killed, or -1 if it was not running.
  int Stop(std::chrono::seconds grace);

 private:
  long StatusField(const char* name) const;

  pid_t pid_ = -1;
  int stdout_fd_ = -1;
  std::string address_;
};

}  // namespace aeropilot::bench
