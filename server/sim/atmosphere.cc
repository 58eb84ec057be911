#include "server/sim/atmosphere.h"

#include <cmath>

namespace aeropilot::sim {
namespace {

constexpr double kT0 = 288.15;        // K, sea level
constexpr double kP0 = 101325.0;      // Pa
constexpr double kLapse = 0.0065;     // K/m, troposphere
constexpr double kTropopause = 11000.0;
constexpr double kGasConstant = 287.05287;  // J/(kg K)
constexpr double kGammaAir = 1.4;
constexpr double kG0 = 9.80665;       // only inside the hydrostatic exponent

}  // namespace

AtmosphereSample Isa1976(double h_m) {
  const double exponent = kG0 / (kGasConstant * kLapse);
  double t, p;
  if (h_m <= kTropopause) {
    t = kT0 - kLapse * h_m;
    p = kP0 * std::pow(t / kT0, exponent);
  } else {
    t = kT0 - kLapse * kTropopause;
    const double p11 = kP0 * std::pow(t / kT0, exponent);
    p = p11 * std::exp(-kG0 * (h_m - kTropopause) / (kGasConstant * t));
  }
  return {t, p, p / (kGasConstant * t), std::sqrt(kGammaAir * kGasConstant * t)};
}

}  // namespace aeropilot::sim
