#include "nn/action_map.h"

#include "nn/brief_text.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace aeropilot::nn {

namespace {
const char* const kGainNames[4] = {"K_DC", "K_A", "K_I", "K_g"};
}

absl::StatusOr<ActionMap> ActionMap::Create(std::vector<ActionDimension> dims) {
  for (size_t i = 0; i < dims.size(); ++i) {
    const auto& d = dims[i];
    const std::string field = "action_map[" + std::to_string(i) + "] (" + BriefText(d.name) + ")";
    if (!std::isfinite(d.low) || !std::isfinite(d.high) || !(d.low < d.high))
      return absl::InvalidArgumentError(field + ": need finite low < high");
    if (d.scale == ActionScale::kLog && !(d.low * d.high > 0.0))
      return absl::InvalidArgumentError(field + ": a log scale needs nonzero bounds of one sign");
  }
  return ActionMap(std::move(dims));
}

ActionMap ActionMap::PaperGains() {
  const double max[4] = {3.0, 0.05, 100.0, 2.0};
  std::vector<ActionDimension> dims;
  for (int i = 0; i < 4; ++i) dims.push_back({kGainNames[i], -max[i], max[i], ActionScale::kLinear});
  return ActionMap(std::move(dims));
}

ActionMap ActionMap::SignAwareGains() {
  return ActionMap({{"K_DC", 0.0, 3.0, ActionScale::kLinear},
                    {"K_A", 0.0, 0.05, ActionScale::kLinear},
                    {"K_I", 0.0, 100.0, ActionScale::kLinear},
                    {"K_g", -2.0, 0.0, ActionScale::kLinear}});
}

ActionMap ActionMap::Fin() {
  const double max = 30.0 * std::numbers::pi / 180.0;
  return ActionMap({{"delta_c", -max, max, ActionScale::kLinear}});
}

double ActionMap::Map(int i, double u) const {
  const auto& d = dims_[i];
  const double s = 0.5 * (std::clamp(u, -1.0, 1.0) + 1.0);
  if (d.scale == ActionScale::kLinear) return d.low + (d.high - d.low) * s;
  const double sign = d.low > 0.0 ? 1.0 : -1.0;
  const double lo = std::log(std::abs(d.low)), hi = std::log(std::abs(d.high));
  return sign * std::exp(lo + (hi - lo) * s);
}

double ActionMap::Unmap(int i, double a) const {
  const auto& d = dims_[i];
  const double c = std::clamp(a, d.low, d.high);
  double s;
  if (d.scale == ActionScale::kLinear) {
    s = (c - d.low) / (d.high - d.low);
  } else {
    const double lo = std::log(std::abs(d.low)), hi = std::log(std::abs(d.high));
    s = (std::log(std::abs(c)) - lo) / (hi - lo);
  }
  return 2.0 * s - 1.0;
}

nlohmann::json ActionMap::ToJson() const {
  nlohmann::json dims = nlohmann::json::array();
  for (const auto& d : dims_)
    dims.push_back({{"name", d.name},
                    {"low", d.low},
                    {"high", d.high},
                    {"scale", d.scale == ActionScale::kLog ? "log" : "linear"}});
  return dims;
}

absl::StatusOr<ActionMap> ActionMap::FromJson(const nlohmann::json& j) {
  if (!j.is_array()) return absl::InvalidArgumentError("action_map: expected a list of dimensions");
  std::vector<ActionDimension> dims;
  for (size_t i = 0; i < j.size(); ++i) {
    const std::string field = "action_map[" + std::to_string(i) + "]";
    const nlohmann::json& e = j[i];
    if (!e.is_object()) return absl::InvalidArgumentError(field + ": not an object");
    ActionDimension d;
    if (e.contains("name")) {
      if (!e["name"].is_string()) return absl::InvalidArgumentError(field + ".name: not a string");
      d.name = e["name"].get<std::string>();
    }
    for (const char* bound : {"low", "high"}) {
      if (!e.contains(bound) || !e[bound].is_number())
        return absl::InvalidArgumentError(field + "." + bound + ": missing or not a number");
    }
    d.low = e["low"].get<double>();
    d.high = e["high"].get<double>();
    const nlohmann::json scale = e.value("scale", nlohmann::json("linear"));
    if (scale == "log") d.scale = ActionScale::kLog;
    else if (scale != "linear")
      return absl::InvalidArgumentError(field + ".scale: " + BriefJson(scale) + " is not linear|log");
    dims.push_back(d);
  }
  return Create(std::move(dims));
}

}  // namespace aeropilot::nn
