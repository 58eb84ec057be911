// Text from a checkpoint quoted in an error message, cut to a bounded length:
// a header may hold a megabyte of JSON, and a status message must not echo it.
#pragma once

#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

namespace aeropilot::nn {

inline constexpr size_t kBriefTextMax = 64;

// `text` if short, else its first kBriefTextMax characters, "..." and its length.
inline std::string BriefText(std::string_view text) {
  if (text.size() <= kBriefTextMax) return std::string(text);
  return std::string(text.substr(0, kBriefTextMax)) + "... (" + std::to_string(text.size()) +
         " characters)";
}

// A JSON value as BriefText of its compact form.
inline std::string BriefJson(const nlohmann::json& value) {
  return BriefText(value.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace));
}

}  // namespace aeropilot::nn
