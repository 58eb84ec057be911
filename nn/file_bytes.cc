#include "nn/file_bytes.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <filesystem>

namespace aeropilot::nn {

absl::StatusOr<std::string> ReadOpenFileBytes(int fd, uint64_t max_bytes, const std::string& name) {
  struct stat st {};
  if (::fstat(fd, &st) != 0) return absl::ErrnoToStatus(errno, "cannot stat '" + name + "'");
  if (!S_ISREG(st.st_mode))
    return absl::InvalidArgumentError("'" + name + "' is not a regular file");
  const auto too_large = [&] {
    return absl::ResourceExhaustedError("'" + name + "' is larger than the limit of " +
                                        std::to_string(max_bytes) + " bytes");
  };
  if (static_cast<uint64_t>(st.st_size) > max_bytes) return too_large();
  std::string out(static_cast<size_t>(st.st_size), '\0');
  size_t have = 0;
  for (;;) {
    if (have == out.size()) {
      // The file may have grown since fstat: look for one byte more than the cap allows.
      if (have > max_bytes) return too_large();
      out.resize(std::min<uint64_t>(max_bytes + 1, have + 65536));
    }
    const ssize_t n = ::read(fd, out.data() + have, out.size() - have);
    if (n < 0) {
      if (errno == EINTR) continue;
      return absl::ErrnoToStatus(errno, "cannot read '" + name + "'");
    }
    if (n == 0) break;
    have += static_cast<size_t>(n);
  }
  if (have > max_bytes) return too_large();
  out.resize(have);
  return out;
}

absl::StatusOr<std::string> ReadFileBytes(const std::string& path, uint64_t max_bytes) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY);
  if (fd < 0) return absl::ErrnoToStatus(errno, "cannot open '" + path + "'");
  absl::StatusOr<std::string> bytes = ReadOpenFileBytes(fd, max_bytes, path);
  ::close(fd);
  return bytes;
}

absl::Status WriteFileAtomically(const std::string& path, std::string_view bytes) {
  const std::string tmp = path + kTemporaryFileSuffix;
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd < 0) return absl::ErrnoToStatus(errno, "cannot create '" + tmp + "'");
  size_t written = 0;
  while (written < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + written, bytes.size() - written);
    if (n < 0) {
      if (errno == EINTR) continue;
      const int error = errno;
      ::close(fd);
      return absl::ErrnoToStatus(error, "cannot write '" + tmp + "'");
    }
    written += static_cast<size_t>(n);
  }
  if (::fsync(fd) != 0) {
    const int error = errno;
    ::close(fd);
    return absl::ErrnoToStatus(error, "cannot sync '" + tmp + "'");
  }
  if (::close(fd) != 0) return absl::ErrnoToStatus(errno, "cannot close '" + tmp + "'");
  if (std::rename(tmp.c_str(), path.c_str()) != 0)
    return absl::ErrnoToStatus(errno, "cannot rename to '" + path + "'");
  // Make the rename itself durable.
  std::string dir = std::filesystem::path(path).parent_path().string();
  if (dir.empty()) dir = ".";
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
  return absl::OkStatus();
}

}  // namespace aeropilot::nn
