// The instability test shared by the margin search and the episode metrics:
// does a signal carry a growing oscillation? It looks at the half-cycle
// amplitudes between successive extrema, so a slow trim drift (the fin angle
// creeping as Mach falls) does not count as divergence; only oscillation
// amplitude does.
#pragma once

#include <span>
#include <vector>

namespace aeropilot::eval {

struct OscillationOptions {
  double from_t = 0.0;           // ignore samples before this time (the step transient)
  double amplitude_floor = 1e-6; // half-cycle amplitudes below this are numerical noise
  int min_half_cycles = 4;       // fewer above the floor: no sustained oscillation
  // A growing oscillation is still there at the end of the record: the last
  // half-cycle above the floor must end within this of the last sample
  // (the settling wiggles of a slow transient die out before).
  double max_quiet_at_end_s = 1e300;
};

struct OscillationAnalysis {
  bool growing = false;        // slope of ln(amplitude) > 0 and the oscillation lasts to the end
  double growth_rate_per_s = 0;
  double frequency_hz = 0;     // from the extrema times (0 if too few)
  int half_cycles = 0;         // above the floor, from from_t on
  double last_amplitude = 0;
  // AnalyseEnvelopeGrowth only: half the range of the early window, and the
  // largest half-cycle amplitude of the late one (0 if none above the floor).
  double early_envelope = 0;
  double late_envelope = 0;
};

// t increasing, s the signal sampled at t (a rate signal, e.g. delta_dot,
// so that a slow drift contributes little to half-cycle amplitudes).
OscillationAnalysis AnalyseOscillation(std::span<const double> t, std::span<const double> s,
                                       const OscillationOptions& options);

// Growth, not presence: the perturbed signal s (at t) minus the nominal one
// (at nominal_t, linearly interpolated; the perturbed record may be
// shorter), analysed as AnalyseOscillation does, is `growing` only if that
// difference's envelope grows faster than min_growth_per_s (ln amplitude per
// second). A decaying oscillation, and the nominal response's own ripple
// carried along by the perturbed one, are never growing.
OscillationAnalysis AnalyseDeviation(std::span<const double> t, std::span<const double> s,
                                     std::span<const double> nominal_t,
                                     std::span<const double> nominal,
                                     const OscillationOptions& options, double min_growth_per_s);

// Growth relative to the signal's own early envelope (the episode verdict):
// s carries a growing oscillation only if AnalyseOscillation from o.from_t
// calls it growing, its ln-amplitude slope exceeds min_growth_per_s, and the
// largest half-cycle amplitude whose midpoint lies at or after late_from_t
// exceeds the early envelope, half the range of s over [early_from_t,
// o.from_t) (the tail of a step transient, oscillating or not). A decaying
// oscillation, a sustained ripple whose amplitudes scatter (slope of either
// sign by chance) and wiggles at the floor after a larger transient are
// therefore never growing. early_from_t <= o.from_t <= late_from_t.
OscillationAnalysis AnalyseEnvelopeGrowth(std::span<const double> t, std::span<const double> s,
                                          const OscillationOptions& o, double early_from_t,
                                          double late_from_t, double min_growth_per_s);

// The mean of s over the trailing `window` samples (fewer at the start);
// window 1 returns s. Over a decision interval of a policy that holds its
// gains for `window` samples, this removes the forced step the actuator rate
// takes at every gain change (a periodic train at the decision rate and its
// harmonics, which the mean over exactly one period cancels), keeping the
// slower closed-loop modes.
std::vector<double> TrailingMean(std::span<const double> s, int window);

}  // namespace aeropilot::eval
