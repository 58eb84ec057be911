#include "rpc/listener.h"

#include <arpa/inet.h>
#include <dirent.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>

#include <spdlog/spdlog.h>

#include "absl/status/status.h"

namespace aeropilot::rpc {
namespace {

constexpr const char* kUnixScheme = "unix:";

int64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

uint64_t InodeOf(int fd) {
  struct stat st;
  if (fstat(fd, &st) != 0 || !S_ISSOCK(st.st_mode)) return 0;
  return st.st_ino;
}

// The inode of the socket file at `path` (0 if there is none).
uint64_t InodeOfPath(const std::string& path) {
  struct stat st;
  if (lstat(path.c_str(), &st) != 0 || !S_ISSOCK(st.st_mode)) return 0;
  return st.st_ino;
}

int OpenDescriptors() {
  int n = 0;
  if (DIR* dir = opendir("/proc/self/fd")) {
    while (readdir(dir) != nullptr) ++n;
    closedir(dir);
    n -= 3;  // ".", ".." and the directory's own descriptor
  }
  return n;
}

// "HOST:PORT" -> host without brackets and port; false if malformed.
bool SplitHostPort(const std::string& address, std::string* host, std::string* port) {
  const size_t colon = address.rfind(':');
  if (colon == std::string::npos || colon == 0) return false;
  *host = address.substr(0, colon);
  *port = address.substr(colon + 1);
  if (host->front() == '[') {
    if (host->back() != ']') return false;
    *host = host->substr(1, host->size() - 2);
  }
  return !port->empty();
}

// A listening socket bound to `ai` at `port` (0: any), or -1 with errno set.
int ListenOn(const addrinfo* ai, int port) {
  sockaddr_storage addr{};
  std::memcpy(&addr, ai->ai_addr, ai->ai_addrlen);
  if (ai->ai_family == AF_INET) {
    reinterpret_cast<sockaddr_in*>(&addr)->sin_port = htons(static_cast<uint16_t>(port));
  } else {
    reinterpret_cast<sockaddr_in6*>(&addr)->sin6_port = htons(static_cast<uint16_t>(port));
  }
  const int fd = socket(ai->ai_family, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd < 0) return -1;
  const int one = 1, zero = 0;
  setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  // "[::]" takes IPv4 clients too, as gRPC's own listener does.
  if (ai->ai_family == AF_INET6) setsockopt(fd, IPPROTO_IPV6, IPV6_V6ONLY, &zero, sizeof zero);
  if (bind(fd, reinterpret_cast<sockaddr*>(&addr), ai->ai_addrlen) != 0 ||
      listen(fd, SOMAXCONN) != 0) {
    const int saved = errno;
    close(fd);
    errno = saved;
    return -1;
  }
  return fd;
}

// The path of "unix:PATH" or "unix:///ABSOLUTE-PATH" (gRPC's spellings).
std::string UnixPath(const std::string& address) {
  std::string path = address.substr(std::strlen(kUnixScheme));
  if (path.rfind("//", 0) == 0) path.erase(0, 2);
  return path;
}

// A listening Unix domain socket at `path` (a stale socket file there, which
// no server answers on, is replaced).
absl::StatusOr<int> ListenOnUnix(const std::string& address, const std::string& path) {
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  if (path.empty() || path.size() >= sizeof addr.sun_path) {
    return absl::InvalidArgumentError("--address: '" + address + "': a unix: path has 1 to " +
                                      std::to_string(sizeof addr.sun_path - 1) + " bytes");
  }
  std::memcpy(addr.sun_path, path.data(), path.size());
  const auto cannot = [&](const std::string& why) {
    return absl::UnavailableError("cannot listen on " + address + ": " + why);
  };
  const auto* sa = reinterpret_cast<const sockaddr*>(&addr);
  struct stat st;
  if (lstat(path.c_str(), &st) == 0) {
    if (!S_ISSOCK(st.st_mode)) return cannot("the path exists and is not a socket");
    const int probe = socket(AF_UNIX, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
    const int error = probe < 0 ? errno : connect(probe, sa, sizeof addr) == 0 ? 0 : errno;
    if (probe >= 0) close(probe);
    if (error != ECONNREFUSED) {
      return cannot(error == 0 || error == EAGAIN ? "a server is listening on it"
                                                  : std::strerror(error));
    }
    unlink(path.c_str());  // left by a server that is gone
  }
  const int fd = socket(AF_UNIX, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd < 0) return cannot(std::strerror(errno));
  if (bind(fd, sa, sizeof addr) != 0 || listen(fd, SOMAXCONN) != 0) {
    const int saved = errno;
    close(fd);
    return cannot(std::strerror(saved));
  }
  return fd;
}

int BoundPort(int fd) {
  sockaddr_storage addr{};
  socklen_t len = sizeof addr;
  getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
  return addr.ss_family == AF_INET ? ntohs(reinterpret_cast<sockaddr_in*>(&addr)->sin_port)
                                   : ntohs(reinterpret_cast<sockaddr_in6*>(&addr)->sin6_port);
}

}  // namespace

bool IsUnixSocketAddress(const std::string& address) {
  return address.rfind(kUnixScheme, 0) == 0;
}

absl::StatusOr<std::unique_ptr<Listener>> Listener::Bind(
    const std::string& address, const ServerLimits& limits,
    std::shared_ptr<grpc::ServerCredentials> credentials, grpc::ServerBuilder& builder) {
  const auto listener = [&](std::vector<int> sockets, int port, std::string bound,
                            std::string unix_path) {
    auto acceptor = builder.experimental().AddExternalConnectionAcceptor(
        grpc::ServerBuilder::experimental_type::ExternalConnectionType::FROM_FD,
        std::move(credentials));
    return std::unique_ptr<Listener>(new Listener(std::move(sockets), port, std::move(bound),
                                                  std::move(unix_path), limits,
                                                  std::move(acceptor)));
  };
  if (IsUnixSocketAddress(address)) {
    const std::string path = UnixPath(address);
    absl::StatusOr<int> fd = ListenOnUnix(address, path);
    if (!fd.ok()) return fd.status();
    return listener({*fd}, 0, kUnixScheme + path, path);
  }
  std::string host, port_text;
  if (!SplitHostPort(address, &host, &port_text)) {
    return absl::InvalidArgumentError("--address: '" + address +
                                      "' is not HOST:PORT or unix:PATH");
  }
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  hints.ai_flags = AI_PASSIVE | AI_NUMERICSERV;
  addrinfo* found = nullptr;
  if (const int rc = getaddrinfo(host.c_str(), port_text.c_str(), &hints, &found); rc != 0) {
    return absl::UnavailableError("cannot listen on " + address + ": " + gai_strerror(rc));
  }
  std::vector<int> sockets;
  int port = std::atoi(port_text.c_str());
  std::string error;
  for (const addrinfo* ai = found; ai != nullptr; ai = ai->ai_next) {
    if (ai->ai_family != AF_INET && ai->ai_family != AF_INET6) continue;
    const int fd = ListenOn(ai, port);
    if (fd < 0) {
      error = std::strerror(errno);
      continue;
    }
    if (port == 0) port = BoundPort(fd);
    sockets.push_back(fd);
  }
  freeaddrinfo(found);
  if (sockets.empty()) {
    return absl::UnavailableError("cannot listen on " + address + " (" + error +
                                  ": port already in use, or not an address of this host)");
  }
  // The host as written (brackets kept), with the bound port.
  std::string bound = address.substr(0, address.rfind(':')) + ":" + std::to_string(port);
  return listener(std::move(sockets), port, std::move(bound), "");
}

Listener::Listener(std::vector<int> sockets, int port, std::string address, std::string unix_path,
                   const ServerLimits& limits,
                   std::unique_ptr<grpc::experimental::ExternalConnectionAcceptor> acceptor)
    : sockets_(std::move(sockets)),
      port_(port),
      address_(std::move(address)),
      unix_path_(std::move(unix_path)),
      limits_(limits),
      acceptor_(std::move(acceptor)) {
  wake_fd_ = eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
  reserve_fd_ = open("/dev/null", O_RDONLY | O_CLOEXEC);
  unix_inode_ = unix_path_.empty() ? 0 : InodeOfPath(unix_path_);
}

Listener::~Listener() {
  Stop();
  for (int fd : sockets_) close(fd);
  if (wake_fd_ >= 0) close(wake_fd_);
  if (reserve_fd_ >= 0) close(reserve_fd_);
}

void Listener::Start() {
  rlimit nofile{};
  getrlimit(RLIMIT_NOFILE, &nofile);
  const int64_t budget = static_cast<int64_t>(std::min<rlim_t>(nofile.rlim_cur, 1 << 30)) -
                         OpenDescriptors() - limits_.fd_reserve;
  const uint32_t cap = static_cast<uint32_t>(
      std::clamp<int64_t>(budget, 1, static_cast<int64_t>(limits_.max_connections)));
  cap_ = cap;
  if (cap < limits_.max_connections) {
    spdlog::warn("connections capped at {} (RLIMIT_NOFILE {} - open descriptors - --fd-reserve "
                 "{}), below --max-connections {}",
                 cap, nofile.rlim_cur, limits_.fd_reserve, limits_.max_connections);
  }
  open_.reserve(cap);
  thread_ = std::thread([this] { Run(); });
}

void Listener::Stop() {
  if (stopping_.exchange(true)) return;
  if (thread_.joinable()) {
    const uint64_t one = 1;
    (void)!write(wake_fd_, &one, sizeof one);
    thread_.join();
  }
  // New clients then fail at once (no such file) rather than wait on a
  // queue nobody accepts from; a file another server made since is kept.
  if (unix_inode_ != 0 && InodeOfPath(unix_path_) == unix_inode_) unlink(unix_path_.c_str());
}

Listener::Counts Listener::counts() const {
  return Counts{accepted_.load(), refused_at_cap_.load(), refused_emfile_.load()};
}

void Listener::Run() {
  std::vector<pollfd> fds;
  for (int fd : sockets_) fds.push_back(pollfd{fd, POLLIN, 0});
  fds.push_back(pollfd{wake_fd_, POLLIN, 0});
  bool pause = false;
  while (!stopping_) {
    if (pause) {
      // Descriptors ran out: give the server time to close some.
      pollfd wake{wake_fd_, POLLIN, 0};
      poll(&wake, 1, 50);
      pause = false;
      continue;
    }
    if (poll(fds.data(), fds.size(), -1) < 0) continue;  // EINTR
    for (size_t i = 0; i + 1 < fds.size() && !stopping_; ++i) {
      if ((fds[i].revents & POLLIN) == 0) continue;
      const uint64_t emfile_before = refused_emfile_;
      AcceptFrom(fds[i].fd);
      pause = pause || refused_emfile_ != emfile_before;
    }
  }
}

void Listener::AcceptFrom(int socket) {
  for (;;) {
    const int fd = accept4(socket, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
    if (fd < 0) {
      const int error = errno;
      if (error == EINTR || error == ECONNABORTED || error == EPROTO) continue;
      if (error == EMFILE || error == ENFILE || error == ENOBUFS || error == ENOMEM) {
        // Free one descriptor to take the waiting connection off the queue
        // and close it, so the client learns at once and the queue drains.
        // Every connection waiting now is taken the same way.
        if (reserve_fd_ >= 0) close(reserve_fd_);
        uint64_t refused = 0;
        for (int c; (c = accept4(socket, nullptr, nullptr, SOCK_CLOEXEC)) >= 0; ++refused) {
          close(c);
        }
        reserve_fd_ = open("/dev/null", O_RDONLY | O_CLOEXEC);
        const uint64_t before = refused_emfile_.fetch_add(std::max<uint64_t>(refused, 1));
        if (before / 1000 != (before + std::max<uint64_t>(refused, 1)) / 1000 || before == 0) {
          spdlog::error("accept: {} ({} connections refused so far); the listener goes on",
                        std::strerror(error), refused_emfile_.load());
        }
      }
      return;  // EAGAIN, or paused after EMFILE
    }
    if (AtCap()) {
      close(fd);
      if (refused_at_cap_++ % 1000 == 0) {
        spdlog::warn("{} connections open (--max-connections / descriptor budget): refusing new "
                     "ones ({} so far)",
                     cap_.load(), refused_at_cap_.load());
      }
      continue;
    }
    if (unix_path_.empty()) {
      const int one = 1;
      setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    }
    const uint64_t inode = InodeOf(fd);
    // A descriptor number seen again belongs to a connection that ended.
    auto same = std::find_if(open_.begin(), open_.end(), [&](auto& e) { return e.first == fd; });
    if (same != open_.end()) {
      same->second = inode;
    } else {
      open_.emplace_back(fd, inode);
    }
    ++accepted_;
    grpc::experimental::ExternalConnectionAcceptor::NewConnectionParameters p;
    p.listener_fd = socket;
    p.fd = fd;
    acceptor_->HandleNewConnection(&p);
  }
}

bool Listener::AtCap() {
  if (open_.size() < cap_) return false;
  // Forget connections gRPC has closed; at most every millisecond, so a
  // flood at the cap costs one scan per millisecond, not one per connection.
  const int64_t now = NowNs();
  if (now - last_prune_ns_ < 1'000'000) return true;
  last_prune_ns_ = now;
  std::erase_if(open_, [](const auto& e) { return InodeOf(e.first) != e.second; });
  return open_.size() >= cap_;
}

}  // namespace aeropilot::rpc
