#include "server/eval/oscillation.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace aeropilot::eval {

namespace {

// Half-cycle amplitudes (at the midpoints between successive extrema from
// from_t on) that reach the floor, and when the last of them ended.
struct HalfCycles {
  std::vector<double> t, amp;
  double last_end = -1e300;
};

HalfCycles FindHalfCycles(std::span<const double> t, std::span<const double> s, double from_t,
                          double floor) {
  // Extrema: sign changes of the first difference (plateaus count once).
  std::vector<double> ext_t, ext_v;
  int prev_sign = 0;
  for (size_t i = 1; i < s.size(); ++i) {
    const double d = s[i] - s[i - 1];
    const int sign = d > 0 ? 1 : (d < 0 ? -1 : 0);
    if (sign == 0) continue;
    if (prev_sign != 0 && sign != prev_sign && t[i - 1] >= from_t) {
      ext_t.push_back(t[i - 1]);
      ext_v.push_back(s[i - 1]);
    }
    prev_sign = sign;
  }
  HalfCycles h;
  for (size_t i = 1; i < ext_v.size(); ++i) {
    const double a = 0.5 * std::abs(ext_v[i] - ext_v[i - 1]);
    if (a >= floor) {
      h.t.push_back(0.5 * (ext_t[i] + ext_t[i - 1]));
      h.amp.push_back(a);
      h.last_end = ext_t[i];
    }
  }
  return h;
}

}  // namespace

OscillationAnalysis AnalyseOscillation(std::span<const double> t, std::span<const double> s,
                                       const OscillationOptions& o) {
  OscillationAnalysis r;
  const HalfCycles h = FindHalfCycles(t, s, o.from_t, o.amplitude_floor);
  const std::vector<double>& amp_t = h.t;
  const std::vector<double>& amp = h.amp;
  const double last_end = h.last_end;
  r.half_cycles = static_cast<int>(amp.size());
  if (!amp.empty()) r.last_amplitude = amp.back();
  if (r.half_cycles < o.min_half_cycles) return r;
  const double span = amp_t.back() - amp_t.front();
  if (span > 0) r.frequency_hz = 0.5 * (r.half_cycles - 1) / span;
  // Least-squares slope of ln(a) against t.
  double st = 0, sl = 0;
  for (size_t i = 0; i < amp.size(); ++i) {
    st += amp_t[i];
    sl += std::log(amp[i]);
  }
  const double n = static_cast<double>(amp.size());
  const double mt = st / n, ml = sl / n;
  double num = 0, den = 0;
  for (size_t i = 0; i < amp.size(); ++i) {
    num += (amp_t[i] - mt) * (std::log(amp[i]) - ml);
    den += (amp_t[i] - mt) * (amp_t[i] - mt);
  }
  r.growth_rate_per_s = den > 0 ? num / den : 0.0;
  const bool lasts = !t.empty() && t.back() - last_end <= o.max_quiet_at_end_s;
  r.growing = r.growth_rate_per_s > 0.0 && lasts;
  return r;
}

OscillationAnalysis AnalyseDeviation(std::span<const double> t, std::span<const double> s,
                                     std::span<const double> nominal_t,
                                     std::span<const double> nominal, const OscillationOptions& o,
                                     double min_growth_per_s) {
  std::vector<double> d;
  d.reserve(s.size());
  size_t j = 0;
  for (size_t i = 0; i < s.size(); ++i) {
    double n = 0.0;
    if (!nominal_t.empty()) {
      while (j + 1 < nominal_t.size() && nominal_t[j + 1] <= t[i]) ++j;
      if (j + 1 < nominal_t.size() && t[i] > nominal_t[j]) {
        const double w = (t[i] - nominal_t[j]) / (nominal_t[j + 1] - nominal_t[j]);
        n = nominal[j] + w * (nominal[j + 1] - nominal[j]);
      } else {
        n = nominal[j];
      }
    }
    d.push_back(s[i] - n);
  }
  OscillationAnalysis a = AnalyseOscillation(t.first(d.size()), d, o);
  a.growing = a.growing && a.growth_rate_per_s > min_growth_per_s;
  return a;
}

OscillationAnalysis AnalyseEnvelopeGrowth(std::span<const double> t, std::span<const double> s,
                                          const OscillationOptions& o, double early_from_t,
                                          double late_from_t, double min_growth_per_s) {
  OscillationAnalysis a = AnalyseOscillation(t, s, o);
  // The early envelope is half the signal's range, oscillating or not: the
  // tail of the step transient is often a monotone recovery.
  double lo = 1e300, hi = -1e300;
  for (size_t i = 0; i < s.size(); ++i) {
    if (t[i] >= early_from_t && t[i] < o.from_t) {
      lo = std::min(lo, s[i]);
      hi = std::max(hi, s[i]);
    }
  }
  if (hi >= lo) a.early_envelope = 0.5 * (hi - lo);
  const HalfCycles h = FindHalfCycles(t, s, late_from_t, o.amplitude_floor);
  for (const double amp : h.amp) a.late_envelope = std::max(a.late_envelope, amp);
  a.growing = a.growing && a.growth_rate_per_s > min_growth_per_s &&
              a.late_envelope > a.early_envelope;
  return a;
}

std::vector<double> TrailingMean(std::span<const double> s, int window) {
  std::vector<double> out(s.size());
  const size_t w = static_cast<size_t>(std::max(window, 1));
  double sum = 0.0;
  for (size_t i = 0; i < s.size(); ++i) {
    sum += s[i];
    if (i >= w) sum -= s[i - w];
    out[i] = sum / static_cast<double>(std::min(i + 1, w));
  }
  return out;
}

}  // namespace aeropilot::eval
