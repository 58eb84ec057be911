#include "nn/action_map.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

namespace aeropilot::nn {

namespace {
const char* const kGainNames[4] = {"K_DC", "K_A", "K_I", "K_g"};
}

ActionMap::ActionMap(std::vector<ActionDimension> dims) : dims_(std::move(dims)) {
  for (size_t i = 0; i < dims_.size(); ++i) {
    const auto& d = dims_[i];
    const std::string field = "action_map[" + std::to_string(i) + "] (" + d.name + ")";
    if (!std::isfinite(d.low) || !std::isfinite(d.high) || !(d.low < d.high))
      throw std::invalid_argument(field + ": need finite low < high");
    if (d.scale == ActionScale::kLog && !(d.low * d.high > 0.0))
      throw std::invalid_argument(field + ": a log scale needs nonzero bounds of one sign");
  }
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

void ActionMap::Apply(std::span<const double> u, std::span<double> action) const {
  for (int i = 0; i < size(); ++i) action[i] = Map(i, u[i]);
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

ActionMap ActionMap::FromJson(const nlohmann::json& j) {
  if (!j.is_array()) throw std::invalid_argument("action_map: expected a list of dimensions");
  std::vector<ActionDimension> dims;
  for (size_t i = 0; i < j.size(); ++i) {
    const std::string field = "action_map[" + std::to_string(i) + "]";
    try {
      ActionDimension d;
      d.name = j[i].value("name", "");
      d.low = j[i].at("low").get<double>();
      d.high = j[i].at("high").get<double>();
      const std::string scale = j[i].value("scale", "linear");
      if (scale == "log") d.scale = ActionScale::kLog;
      else if (scale != "linear") throw std::invalid_argument("scale '" + scale + "' is not linear|log");
      dims.push_back(d);
    } catch (const nlohmann::json::exception& e) {
      throw std::invalid_argument(field + ": " + e.what());
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(field + ": " + e.what());
    }
  }
  return ActionMap(std::move(dims));
}

}  // namespace aeropilot::nn
