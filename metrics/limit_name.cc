#include "metrics/limit_name.h"

namespace aeropilot::metrics {

std::string LimitNamedBy(std::string_view message) {
  constexpr size_t kMaxLength = 64;
  const size_t colon = message.find(':');
  if (colon == std::string_view::npos || colon == 0) return "unnamed";
  std::string name;
  int depth = 0;  // inside "[...]"
  for (const char c : message.substr(0, colon)) {
    if (c == '[') {
      ++depth;
    } else if (c == ']') {
      if (--depth < 0) return "unnamed";
    } else if (depth == 0) {
      const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                      c == '_' || c == '.' || c == '-';
      if (!ok) return "unnamed";
      name += c;
    }
  }
  if (depth != 0 || name.empty() || name.size() > kMaxLength) return "unnamed";
  return name;
}

}  // namespace aeropilot::metrics
