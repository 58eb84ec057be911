// The limit a RESOURCE_EXHAUSTED message names. The project's errors name the
// field or the limit first ("steps: 5000 items exceed the batch limit of
// 4096", "count: ... exceed this server's limit of ..."), so the text before
// the first ':' is the limit, with list indexes dropped ("resets[3].x" ->
// "resets.x") so that one limit is one label value. A message without such a
// name (more than 64 characters, or other characters than letters, digits and
// "_.-") gives "unnamed": the label set stays small whatever a message says.
#pragma once

#include <string>
#include <string_view>

namespace aeropilot::metrics {

std::string LimitNamedBy(std::string_view message);

}  // namespace aeropilot::metrics
