#include "server/eval/checkpoint_directory.h"

#include <fcntl.h>
#include <linux/openat2.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <vector>

#include "nn/brief_text.h"
#include "nn/file_bytes.h"

namespace aeropilot::eval {
namespace {

constexpr char kField[] = "policy.checkpoint_path: ";
constexpr int kFileFlags = O_RDONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY | O_NOFOLLOW;

std::string Shown(std::string_view path) { return "'" + nn::BriefText(path) + "'"; }

// The components of a path inside the directory, or empty with `why` set.
std::vector<std::string> Components(std::string_view relative, std::string* why) {
  std::vector<std::string> parts;
  size_t start = 0;
  while (start <= relative.size()) {
    size_t end = relative.find('/', start);
    if (end == std::string_view::npos) end = relative.size();
    const std::string_view part = relative.substr(start, end - start);
    if (part == "..") {
      *why = "'..' is not allowed";
      return {};
    }
    if (!part.empty() && part != ".") parts.emplace_back(part);
    start = end + 1;
  }
  if (parts.empty()) *why = "names no file";
  return parts;
}

}  // namespace

absl::StatusOr<std::shared_ptr<const CheckpointDirectory>> CheckpointDirectory::Open(
    const std::string& path, Resolution resolution) {
  const int fd = ::open(path.c_str(), O_PATH | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) {
    return absl::InvalidArgumentError("--checkpoint-dir: cannot open directory '" + path +
                                      "': " + std::strerror(errno));
  }
  std::string clean = path;
  while (clean.size() > 1 && clean.back() == '/') clean.pop_back();
  return std::shared_ptr<const CheckpointDirectory>(
      new CheckpointDirectory(fd, std::move(clean), resolution));
}

CheckpointDirectory::~CheckpointDirectory() { ::close(fd_); }

int CheckpointDirectory::OpenPerComponent(const std::vector<std::string>& parts) const {
  int dir = fd_;
  for (size_t i = 0; i + 1 < parts.size(); ++i) {
    // O_NOFOLLOW with O_PATH opens a link itself, which O_DIRECTORY then refuses.
    const int next = ::openat(dir, parts[i].c_str(), O_PATH | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
    const int error = errno;
    if (dir != fd_) ::close(dir);
    if (next < 0) {
      errno = error;
      return -1;
    }
    dir = next;
  }
  const int fd = ::openat(dir, parts.back().c_str(), kFileFlags);
  const int error = errno;
  if (dir != fd_) ::close(dir);
  errno = error;
  return fd;
}

int CheckpointDirectory::OpenBeneath(const std::vector<std::string>& parts) const {
  if (resolution_ == Resolution::kOpenat2) {
    open_how how{};
    how.flags = kFileFlags;
    how.resolve = RESOLVE_BENEATH | RESOLVE_NO_SYMLINKS | RESOLVE_NO_MAGICLINKS;
    std::string relative;
    for (const std::string& part : parts) relative += (relative.empty() ? "" : "/") + part;
    const long fd = ::syscall(SYS_openat2, fd_, relative.c_str(), &how, sizeof(how));
    // ENOSYS: a kernel before 5.6; EPERM: a seccomp filter (older container
    // runtimes) that does not know the call.
    if (fd >= 0 || (errno != ENOSYS && errno != EPERM)) return static_cast<int>(fd);
  }
  return OpenPerComponent(parts);
}

absl::StatusOr<std::string> CheckpointDirectory::Read(std::string_view requested,
                                                      uint64_t max_bytes) const {
  const auto outside = [&](const std::string& why) {
    return absl::InvalidArgumentError(
        std::string(kField) + Shown(requested) +
        " must name a file inside the checkpoint directory (--checkpoint-dir), relative to it: " +
        why);
  };
  if (requested.find('\0') != std::string_view::npos) return outside("it holds a NUL byte");
  std::string_view relative = requested;
  if (!relative.empty() && relative.front() == '/') {
    const std::string prefix = path_ == "/" ? "/" : path_ + "/";
    if (relative.substr(0, prefix.size()) != prefix)
      return outside("an absolute path must start with the directory's own");
    relative.remove_prefix(prefix.size());
  }
  std::string why;
  const std::vector<std::string> parts = Components(relative, &why);
  if (parts.empty()) return outside(why);

  const std::string unreadable =
      std::string(kField) + Shown(requested) +
      " is not a readable regular file in the checkpoint directory (missing, unreadable, not a "
      "regular file, or reached through a symbolic link)";
  const int fd = OpenBeneath(parts);
  if (fd < 0) return absl::InvalidArgumentError(unreadable);
  absl::StatusOr<std::string> bytes = nn::ReadOpenFileBytes(fd, max_bytes, std::string(relative));
  ::close(fd);
  if (bytes.ok()) return bytes;
  if (absl::IsResourceExhausted(bytes.status())) {
    return absl::ResourceExhaustedError(std::string(kField) + Shown(requested) +
                                        " is larger than the checkpoint limit of " +
                                        std::to_string(max_bytes) +
                                        " bytes (max_bytes, --max-checkpoint-mb)");
  }
  return absl::InvalidArgumentError(unreadable);
}

}  // namespace aeropilot::eval
