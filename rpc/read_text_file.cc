#include "rpc/read_text_file.h"

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>

#include "absl/status/status.h"

namespace aeropilot::rpc {
namespace {

absl::Status CannotRead(int error_number, const std::string& message) {
  switch (error_number) {
    case ENOENT:
    case ENOTDIR:
      return absl::NotFoundError(message);
    case EACCES:
    case EPERM:
      return absl::PermissionDeniedError(message);
    default:
      return absl::InvalidArgumentError(message);
  }
}

}  // namespace

absl::StatusOr<std::string> ReadTextFile(const std::string& path, const std::string& field) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    const int error_number = errno;
    return CannotRead(error_number,
                      field + ": cannot read '" + path + "': " + std::strerror(error_number));
  }
  std::ostringstream buffer;
  buffer << in.rdbuf();
  if (in.bad()) return absl::InvalidArgumentError(field + ": error reading '" + path + "'");
  return buffer.str();
}

}  // namespace aeropilot::rpc
