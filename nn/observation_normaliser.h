// Observation normalisation applied before the networks: x_n = (x - offset) / scale.
// The paper divides (alpha, M, h) by (20 deg, 4, 14000 m) with zero offset;
// "normalisation off" is offset 0, scale 1.
#pragma once

#include <span>
#include <vector>

#include <absl/status/statusor.h>
#include <nlohmann/json.hpp>

namespace aeropilot::nn {

class ObservationNormaliser {
 public:
  ObservationNormaliser() = default;
  // Fails (InvalidArgument, naming the entry) if the sizes differ, a scale is
  // not finite and > 0, or an offset is not finite.
  static absl::StatusOr<ObservationNormaliser> Create(std::vector<double> offset,
                                                      std::vector<double> scale);

  // Identity normalisation of `n` inputs.
  static ObservationNormaliser Identity(int n);
  // The paper's (alpha, M, h) / (20 deg, 4, 14000 m).
  static ObservationNormaliser PaperGains();

  int size() const { return static_cast<int>(scale_.size()); }
  double Apply(int i, double x) const { return (x - offset_[i]) / scale_[i]; }
  const std::vector<double>& offset() const { return offset_; }
  const std::vector<double>& scale() const { return scale_; }

  nlohmann::json ToJson() const;
  static absl::StatusOr<ObservationNormaliser> FromJson(const nlohmann::json& j);

 private:
  ObservationNormaliser(std::vector<double> offset, std::vector<double> scale)
      : offset_(std::move(offset)), scale_(std::move(scale)) {}

  std::vector<double> offset_, scale_;
};

}  // namespace aeropilot::nn
