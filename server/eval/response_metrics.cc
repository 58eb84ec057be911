#include "server/eval/response_metrics.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace aeropilot::eval {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// First time the normalised progress p(t) = (az - az0) / (cmd - az0)
// reaches `level`, interpolated between samples.
double FirstCrossing(std::span<const double> t, std::span<const double> p, double level) {
  if (p[0] >= level) return t[0];
  for (size_t i = 1; i < p.size(); ++i) {
    if (p[i] >= level) {
      const double f = (level - p[i - 1]) / (p[i] - p[i - 1]);
      return t[i - 1] + f * (t[i] - t[i - 1]);
    }
  }
  return kInf;
}

}  // namespace

StepResponseMetrics ComputeStepMetrics(std::span<const double> t, std::span<const double> az,
                                       double cmd) {
  StepResponseMetrics m;
  const size_t n = az.size();
  const double scale = std::abs(cmd);
  const double az0 = az[0];
  const double dir = cmd >= az0 ? 1.0 : -1.0;  // direction of the approach

  std::vector<double> p(n);
  const double span = cmd - az0;
  for (size_t i = 0; i < n; ++i) p[i] = span != 0 ? (az[i] - az0) / span : 1.0;
  const double t10 = FirstCrossing(t, p, 0.1), t90 = FirstCrossing(t, p, 0.9);
  m.rise_time_s = std::isfinite(t90) ? t90 - t10 : kInf;

  double over = 0, under = 0;
  for (size_t i = 0; i < n; ++i) {
    over = std::max(over, dir * (az[i] - cmd));
    under = std::max(under, dir * (az0 - az[i]));
  }
  m.overshoot_pct = 100.0 * over / scale;
  m.undershoot_pct = 100.0 * under / scale;

  m.settling_time_s = t[0];
  for (size_t i = n; i-- > 0;) {
    if (!(std::abs(az[i] - cmd) <= kSettlingBand * scale)) {
      m.settling_time_s = i + 1 < n ? t[i + 1] : kInf;
      break;
    }
  }

  const size_t tail = std::max<size_t>(1, static_cast<size_t>(std::ceil(kSteadyStateFraction * n)));
  double sum = 0;
  for (size_t i = n - tail; i < n; ++i) sum += az[i];
  m.steady_state_error_pct = 100.0 * std::abs(sum / tail - cmd) / scale;
  m.final_error_pct = 100.0 * std::abs(az[n - 1] - cmd) / scale;
  return m;
}

}  // namespace aeropilot::eval
