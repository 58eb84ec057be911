#include "nn/observation_normaliser.h"

#include <cmath>
#include <numbers>
#include <string>

namespace aeropilot::nn {

absl::StatusOr<ObservationNormaliser> ObservationNormaliser::Create(std::vector<double> offset,
                                                                    std::vector<double> scale) {
  if (offset.size() != scale.size())
    return absl::InvalidArgumentError("normalisation: offset has " + std::to_string(offset.size()) +
                                      " entries, scale " + std::to_string(scale.size()));
  for (size_t i = 0; i < scale.size(); ++i) {
    if (!std::isfinite(scale[i]) || scale[i] <= 0.0)
      return absl::InvalidArgumentError("normalisation.scale[" + std::to_string(i) +
                                        "]: must be finite and > 0");
    if (!std::isfinite(offset[i]))
      return absl::InvalidArgumentError("normalisation.offset[" + std::to_string(i) +
                                        "]: not finite");
  }
  return ObservationNormaliser(std::move(offset), std::move(scale));
}

ObservationNormaliser ObservationNormaliser::Identity(int n) {
  return ObservationNormaliser(std::vector<double>(n, 0.0), std::vector<double>(n, 1.0));
}

ObservationNormaliser ObservationNormaliser::PaperGains() {
  return ObservationNormaliser({0.0, 0.0, 0.0}, {20.0 * std::numbers::pi / 180.0, 4.0, 14000.0});
}

nlohmann::json ObservationNormaliser::ToJson() const {
  return {{"offset", offset_}, {"scale", scale_}};
}

absl::StatusOr<ObservationNormaliser> ObservationNormaliser::FromJson(const nlohmann::json& j) {
  std::vector<double> parts[2];
  const char* const names[2] = {"offset", "scale"};
  for (int k = 0; k < 2; ++k) {
    if (!j.is_object() || !j.contains(names[k]) || !j[names[k]].is_array())
      return absl::InvalidArgumentError(std::string("normalisation.") + names[k] +
                                        ": missing or not a list");
    for (const auto& v : j[names[k]]) {
      if (!v.is_number())
        return absl::InvalidArgumentError(std::string("normalisation.") + names[k] +
                                          ": not a list of numbers");
      parts[k].push_back(v.get<double>());
    }
  }
  return Create(std::move(parts[0]), std::move(parts[1]));
}

}  // namespace aeropilot::nn
