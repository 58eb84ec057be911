// Whole-file reads and atomic writes, shared by the checkpoint readers and
// the trainer's own files.
//
// Reads open the file with O_NONBLOCK (a FIFO or a device never blocks the
// caller in open()), take only regular files, and check the size before
// reading anything (and read at most max_bytes + 1, so a file that grows while
// it is read cannot exceed the cap either). Errors: the file's errno status
// naming the path, INVALID_ARGUMENT for something that is not a regular file,
// RESOURCE_EXHAUSTED naming the cap for a file that is too large.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include <absl/status/status.h>
#include <absl/status/statusor.h>

namespace aeropilot::nn {

absl::StatusOr<std::string> ReadFileBytes(const std::string& path, uint64_t max_bytes);
// The same read of a file already open (`fd` stays open; `name` is what the
// messages call it). Callers that resolve paths themselves (a confined
// directory) open with O_NONBLOCK and read with this.
absl::StatusOr<std::string> ReadOpenFileBytes(int fd, uint64_t max_bytes, const std::string& name);

// What WriteFileAtomically appends to `path` for its temporary file; one left
// behind is a write a crash interrupted, safe to delete.
inline constexpr char kTemporaryFileSuffix[] = ".tmp";
// tmp file + fsync + rename + fsync of the directory.
absl::Status WriteFileAtomically(const std::string& path, std::string_view bytes);

}  // namespace aeropilot::nn
