// The one directory Policy.checkpoint_path may read from (--checkpoint-dir).
//
// Contract:
//  - A requested path is a path inside the directory: relative to it, or
//    absolute with the directory's own path as its prefix. A path with a ".."
//    component, an absolute path elsewhere or a NUL byte is refused from its
//    text alone (INVALID_ARGUMENT), so the answer says nothing about the
//    files outside.
//  - The file is opened beneath the directory without following any symbolic
//    link (openat2 with RESOLVE_BENEATH | RESOLVE_NO_SYMLINKS where the kernel
//    has it, else one openat with O_NOFOLLOW per component), with O_NONBLOCK,
//    so a FIFO or a device never blocks the caller; only regular files are
//    read, and only up to `max_bytes` (checked with fstat before reading).
//  - A file that is missing, unreadable, not a regular file or reached
//    through a link gets one and the same INVALID_ARGUMENT message, with no
//    errno text; a regular file over `max_bytes` gets RESOURCE_EXHAUSTED
//    naming the limit.
//  - Thread-safe; the directory is held open from Open on, so renaming or
//    replacing its path later does not move it.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"

namespace aeropilot::eval {

class CheckpointDirectory {
 public:
  // How paths are resolved beneath the directory: the kernel's openat2
  // (falling back per component where the kernel lacks it), or per component
  // always (the fallback, selectable so that tests cover it on any kernel).
  enum class Resolution { kOpenat2, kPerComponent };

  // Fails (naming --checkpoint-dir) if `path` is not a directory this
  // process can open.
  static absl::StatusOr<std::shared_ptr<const CheckpointDirectory>> Open(
      const std::string& path, Resolution resolution = Resolution::kOpenat2);
  ~CheckpointDirectory();
  CheckpointDirectory(const CheckpointDirectory&) = delete;
  CheckpointDirectory& operator=(const CheckpointDirectory&) = delete;

  // The bytes of `requested` (messages start with "policy.checkpoint_path: ").
  absl::StatusOr<std::string> Read(std::string_view requested, uint64_t max_bytes) const;

  const std::string& path() const { return path_; }

 private:
  CheckpointDirectory(int fd, std::string path, Resolution resolution)
      : fd_(fd), path_(std::move(path)), resolution_(resolution) {}
  // The file of `parts` (checked components: no "..", none empty) opened
  // beneath fd_, or -1 with errno set.
  int OpenBeneath(const std::vector<std::string>& parts) const;
  int OpenPerComponent(const std::vector<std::string>& parts) const;

  int fd_;
  std::string path_;
  Resolution resolution_;
};

}  // namespace aeropilot::eval
