// The listening socket of a server, accepted by this class instead of gRPC.
//
// gRPC 1.51's listener (tcp_server_posix) stops accepting for good after one
// accept() fails with EMFILE, even once descriptors are free again (fixed
// upstream in 1.57). Here one thread accepts and hands each connection to the
// gRPC server through an ExternalConnectionAcceptor (the server's
// credentials, TLS or local, apply as usual), and:
//
// - the connections it has handed over and that are still open are at most
//   min(max_connections, RLIMIT_NOFILE - descriptors open at Start -
//   fd_reserve); a connection past that is accepted and closed at once, so
//   accept() does not reach the descriptor limit in normal operation;
// - one descriptor is held in reserve: if accept() still fails with EMFILE
//   or ENFILE (descriptors taken by something else), the reserve is closed,
//   the waiting connection accepted and closed, the reserve reopened, and
//   accepting goes on (after a short pause, so a full table is no busy loop).
//
// A connection's end is seen by the socket's inode no longer being behind its
// descriptor (gRPC closes it), checked when the count reaches the cap.
//
// Addresses: HOST:PORT (TCP) or unix:PATH / unix:///ABSOLUTE-PATH (a Unix
// domain socket, under the same limits). A socket file left by a server that
// is gone (connect() refused) is replaced; one a live server answers on is
// not. Stop() removes the socket file this listener made.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <grpcpp/server_builder.h>

#include "absl/status/statusor.h"
#include "rpc/server_limits.h"

namespace aeropilot::rpc {

// True for "unix:PATH" (and "unix:///PATH"): an address Listener serves as a
// Unix domain socket.
bool IsUnixSocketAddress(const std::string& address);

class Listener {
 public:
  // Binds and listens on every address of HOST:PORT (HOST a name, an IPv4
  // address or [IPv6]; port 0 picks a free port, the same on all), or on the
  // path of unix:PATH, and registers an acceptor with `builder` for
  // `credentials`. INVALID_ARGUMENT if the address has neither form (or the
  // path is too long), UNAVAILABLE "cannot listen on ..." if it cannot be
  // bound.
  static absl::StatusOr<std::unique_ptr<Listener>> Bind(
      const std::string& address, const ServerLimits& limits,
      std::shared_ptr<grpc::ServerCredentials> credentials, grpc::ServerBuilder& builder);

  ~Listener();  // stops accepting and closes the listening sockets
  Listener(const Listener&) = delete;
  Listener& operator=(const Listener&) = delete;

  int port() const { return port_; }  // 0 for a unix: address
  // The address listened on, as clients dial it: HOST:PORT with the bound
  // port ("127.0.0.1:41377"), or unix:PATH.
  const std::string& address() const { return address_; }

  // Starts accepting; call after the server is built and started.
  void Start();
  // Stops accepting (new connections are refused by the kernel); the
  // connections already handed over stay with the server.
  void Stop();

  struct Counts {
    uint64_t accepted = 0;
    uint64_t refused_at_cap = 0;  // accepted and closed: at the connection cap
    uint64_t refused_emfile = 0;  // accepted with the reserve descriptor and closed
  };
  Counts counts() const;
  // The connection cap in force (known after Start).
  uint32_t connection_cap() const { return cap_.load(); }

 private:
  Listener(std::vector<int> sockets, int port, std::string address, std::string unix_path,
           const ServerLimits& limits,
           std::unique_ptr<grpc::experimental::ExternalConnectionAcceptor> acceptor);
  void Run();
  void AcceptFrom(int socket);
  bool AtCap();

  const std::vector<int> sockets_;
  const int port_;
  const std::string address_;
  const std::string unix_path_;  // "" for TCP
  uint64_t unix_inode_ = 0;      // of the socket file made at unix_path_
  const ServerLimits limits_;
  std::unique_ptr<grpc::experimental::ExternalConnectionAcceptor> acceptor_;
  int wake_fd_ = -1;     // eventfd: Stop wakes the accept thread
  int reserve_fd_ = -1;  // /dev/null, given up to accept past EMFILE
  std::atomic<uint32_t> cap_{0};
  // Connections handed over: descriptor -> socket inode (accept thread only).
  std::vector<std::pair<int, uint64_t>> open_;
  int64_t last_prune_ns_ = 0;
  std::atomic<uint64_t> accepted_{0}, refused_at_cap_{0}, refused_emfile_{0};
  std::thread thread_;
  std::atomic<bool> stopping_{false};
};

}  // namespace aeropilot::rpc
