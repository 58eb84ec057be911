#include "server/protocol/field_status.h"

namespace aeropilot::protocol {

absl::Status PrefixField(std::string_view prefix, const absl::Status& status) {
  if (status.ok() || prefix.empty()) return status;
  std::string message(prefix);
  message += '.';
  message.append(status.message().data(), status.message().size());
  return absl::Status(status.code(), message);
}

std::string ItemPath(std::string_view list, int index) {
  std::string path(list);
  path += '[';
  path += std::to_string(index);
  path += ']';
  return path;
}

}  // namespace aeropilot::protocol
