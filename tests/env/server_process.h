// A server binary (aeropilot-env-server, aeropilot-eval-server) run as a
// child process by a test: stdout on a pipe read line by line, stderr into a
// file read once the process has ended. The one server-process helper of
// the tests (tests/env, tests/eval, tests/trainer) and the load benchmark.
#pragma once

#include <dirent.h>
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <memory>
#include <fstream>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

extern char** environ;

namespace aeropilot::testing {

class ServerProcess {
 public:
  // `binary` is a file name in the build's bin/ directory.
  ServerProcess(const std::string& binary, std::vector<std::string> args) {
    const std::string path = std::string(AEROPILOT_BINARY_DIR) + "/bin/" + binary;
    static int serial = 0;
    stderr_path_ = ::testing::TempDir() + "/" + binary + "." + std::to_string(getpid()) + "." +
                   std::to_string(++serial) + ".stderr";
    args.insert(args.begin(), path);
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    int fds[2];
    EXPECT_EQ(pipe(fds), 0);
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_adddup2(&actions, fds[1], STDOUT_FILENO);
    posix_spawn_file_actions_addclose(&actions, fds[0]);
    posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, stderr_path_.c_str(),
                                     O_WRONLY | O_CREAT | O_TRUNC, 0600);
    EXPECT_EQ(posix_spawn(&pid_, path.c_str(), &actions, nullptr, argv.data(), environ), 0);
    posix_spawn_file_actions_destroy(&actions);
    close(fds[1]);
    out_ = fdopen(fds[0], "r");
  }
  ~ServerProcess() {
    if (pid_ > 0 && !reaped_) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
    if (out_) fclose(out_);
    std::remove(stderr_path_.c_str());
  }
  ServerProcess(const ServerProcess&) = delete;
  ServerProcess& operator=(const ServerProcess&) = delete;

  // An aeropilot-env-server on `address` (default: a free loopback port; an
  // old address restarts one on its port), its announced address read.
  // address() is empty (and the test failed) if it did not start.
  static std::unique_ptr<ServerProcess> EnvServer(const std::string& address = "127.0.0.1:0") {
    auto server = std::make_unique<ServerProcess>("aeropilot-env-server",
                                                  std::vector<std::string>{"--address", address});
    server->ListeningAddress(std::regex("^listening on (\\S+)$"));
    return server;
  }

  // The next stdout line ("" at EOF).
  std::string Line() {
    char buf[512];
    if (!fgets(buf, sizeof buf, out_)) return "";
    std::string s(buf);
    while (!s.empty() && (s.back() == '\n' || s.back() == '\r')) s.pop_back();
    return s;
  }
  // The HOST:PORT the server announces on its first stdout line: `line`'s
  // group 1, with a port other than 0. Otherwise a test failure naming the
  // line and stderr, and "".
  std::string ListeningAddress(const std::regex& line) {
    const std::string first = Line();
    std::smatch m;
    if (!std::regex_search(first, m, line) || m[1].str().ends_with(":0")) {
      ADD_FAILURE() << "unexpected first line '" << first << "'; stderr:\n" << Stderr();
      return "";
    }
    address_ = m[1];
    return address_;
  }
  // What ListeningAddress read ("" before, or if it failed).
  const std::string& address() const { return address_; }
  // The rest of stdout, up to EOF (the process exited or closed it).
  std::string RestOfStdout() {
    std::string all;
    char buf[512];
    while (fgets(buf, sizeof buf, out_)) all += buf;
    return all;
  }
  // What the process wrote on stderr so far (all of it once it has exited).
  std::string Stderr() const {
    std::ifstream f(stderr_path_);
    std::stringstream s;
    s << f.rdbuf();
    return s.str();
  }
  // The TCP ports the process listens on (IPv4 and IPv6), from its socket
  // inodes and /proc/net/tcp{,6}.
  std::set<int> ListeningPorts() const {
    std::set<std::string> inodes;
    const std::string fd_dir = "/proc/" + std::to_string(pid_) + "/fd";
    if (DIR* d = opendir(fd_dir.c_str())) {
      while (dirent* e = readdir(d)) {
        char target[256];
        const std::string link = fd_dir + "/" + e->d_name;
        const ssize_t n = readlink(link.c_str(), target, sizeof target - 1);
        if (n <= 0) continue;
        const std::string t(target, static_cast<size_t>(n));
        if (t.rfind("socket:[", 0) == 0) inodes.insert(t.substr(8, t.size() - 9));
      }
      closedir(d);
    }
    std::set<int> ports;
    for (const char* table : {"/proc/net/tcp", "/proc/net/tcp6"}) {
      std::ifstream f(table);
      std::string line;
      std::getline(f, line);  // header
      while (std::getline(f, line)) {
        std::istringstream s(line);
        std::string slot, local, remote, state, queues, timer, retr, uid, timeout, inode;
        s >> slot >> local >> remote >> state >> queues >> timer >> retr >> uid >> timeout >> inode;
        if (state != "0A" || inodes.count(inode) == 0) continue;  // 0A: LISTEN
        ports.insert(std::stoi(local.substr(local.rfind(':') + 1), nullptr, 16));
      }
    }
    return ports;
  }
  void Signal(int sig) { kill(pid_, sig); }
  // Signal (SIGTERM: a clean shutdown; SIGKILL: a crashed server) and wait;
  // does nothing once the process was reaped.
  void Stop(int sig = SIGTERM, std::chrono::milliseconds timeout = std::chrono::seconds(30)) {
    if (pid_ <= 0 || reaped_) return;
    Signal(sig);
    Wait(timeout);
  }
  // Exit status (-1: did not exit normally within the timeout).
  int Wait(std::chrono::milliseconds timeout = std::chrono::seconds(10)) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    int status = 0;
    while (std::chrono::steady_clock::now() < end) {
      const pid_t r = waitpid(pid_, &status, WNOHANG);
      if (r == pid_) {
        reaped_ = true;
        return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return -1;
  }

 private:
  pid_t pid_ = -1;
  bool reaped_ = false;
  FILE* out_ = nullptr;
  std::string stderr_path_;
  std::string address_;
};

}  // namespace aeropilot::testing
