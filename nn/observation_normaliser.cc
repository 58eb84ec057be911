#include "nn/observation_normaliser.h"

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

namespace aeropilot::nn {

ObservationNormaliser::ObservationNormaliser(std::vector<double> offset, std::vector<double> scale)
    : offset_(std::move(offset)), scale_(std::move(scale)) {
  if (offset_.size() != scale_.size())
    throw std::invalid_argument("normalisation: offset has " + std::to_string(offset_.size()) +
                                " entries, scale " + std::to_string(scale_.size()));
  for (size_t i = 0; i < scale_.size(); ++i) {
    if (!std::isfinite(scale_[i]) || scale_[i] <= 0.0)
      throw std::invalid_argument("normalisation.scale[" + std::to_string(i) +
                                  "]: must be finite and > 0");
    if (!std::isfinite(offset_[i]))
      throw std::invalid_argument("normalisation.offset[" + std::to_string(i) + "]: not finite");
  }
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

ObservationNormaliser ObservationNormaliser::FromJson(const nlohmann::json& j) {
  try {
    return ObservationNormaliser(j.at("offset").get<std::vector<double>>(),
                                 j.at("scale").get<std::vector<double>>());
  } catch (const nlohmann::json::exception& e) {
    throw std::invalid_argument(std::string("normalisation: ") + e.what());
  }
}

}  // namespace aeropilot::nn
