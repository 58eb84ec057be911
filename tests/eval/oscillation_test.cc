#include <cmath>
#include <span>
#include <vector>

#include <gtest/gtest.h>

#include "server/eval/oscillation.h"

namespace aeropilot::eval {
namespace {

OscillationAnalysis Analyse(double sigma, double f, double amp, double drift_per_s,
                            double from = 0.5) {
  std::vector<double> t, s;
  for (int i = 0; i <= 3000; ++i) {
    const double ti = i * 1e-3;
    t.push_back(ti);
    s.push_back(amp * std::exp(sigma * ti) * std::sin(2 * M_PI * f * ti) + drift_per_s * ti);
  }
  OscillationOptions o;
  o.from_t = from;
  o.amplitude_floor = 1e-4;
  return AnalyseOscillation(t, s, o);
}

TEST(Oscillation, GrowingIsGrowingAndReadsItsFrequency) {
  const auto a = Analyse(0.3, 6.5, 0.01, 0.0);
  EXPECT_TRUE(a.growing);
  EXPECT_NEAR(a.growth_rate_per_s, 0.3, 0.02);
  EXPECT_NEAR(a.frequency_hz, 6.5, 0.02);
}

TEST(Oscillation, DecayingUnderADriftIsNotGrowing) {
  // A slow trim drift (SPEC: at 10 km the fin creeps as Mach falls) must not
  // read as divergence, and a decaying oscillation on top of it is stable.
  const auto a = Analyse(-0.5, 5.0, 0.1, 0.5);
  EXPECT_FALSE(a.growing);
  EXPECT_LT(a.growth_rate_per_s, -0.4);
  const auto drift_only = Analyse(0.0, 5.0, 0.0, 2.0);
  EXPECT_FALSE(drift_only.growing);
  EXPECT_EQ(drift_only.half_cycles, 0);
}

TEST(Oscillation, GrowingUnderADriftIsGrowing) {
  const auto a = Analyse(0.2, 20.0, 0.05, 3.0);
  EXPECT_TRUE(a.growing);
  EXPECT_NEAR(a.frequency_hz, 20.0, 0.1);
}

TEST(Oscillation, WigglesThatDieOutBeforeTheEndAreNotGrowing) {
  // A burst of growing ripple between 0.5 and 1.5 s, then quiet: with the
  // end-of-record rule it is a transient, without it growth.
  std::vector<double> t, s;
  for (int i = 0; i <= 3000; ++i) {
    const double ti = i * 1e-3;
    t.push_back(ti);
    s.push_back(ti > 0.5 && ti < 1.5 ? 0.01 * std::exp(ti) * std::sin(2 * M_PI * 4 * ti) : 0.0);
  }
  OscillationOptions o;
  o.from_t = 0.5;
  o.amplitude_floor = 1e-4;
  EXPECT_TRUE(AnalyseOscillation(t, s, o).growing);
  o.max_quiet_at_end_s = 0.3;
  EXPECT_FALSE(AnalyseOscillation(t, s, o).growing);
}

TEST(Oscillation, BelowTheFloorIsNoOscillation) {
  const auto a = Analyse(0.5, 8.0, 1e-6, 0.0);
  EXPECT_FALSE(a.growing);
  EXPECT_EQ(a.half_cycles, 0);
}

// Growth, not presence (AnalyseDeviation): a perturbed response against the
// nominal one, both over 3 s with a slow drift.
struct Pair {
  std::vector<double> t, nominal, perturbed;
};
Pair Responses(double ripple_amp, double ripple_growth_per_s, double mode_amp, double mode_sigma,
               double mode_hz) {
  Pair p;
  for (int i = 0; i <= 3000; ++i) {
    const double ti = i * 1e-3;
    // The nominal response's own ripple (a gain-scheduled policy's ~8 Hz wiggle).
    const double ripple = ripple_amp * std::exp(ripple_growth_per_s * ti) *
                          std::sin(2 * M_PI * 8.0 * ti);
    p.t.push_back(ti);
    p.nominal.push_back(0.3 * ti + ripple);
    p.perturbed.push_back(0.3 * ti + ripple +
                          mode_amp * std::exp(mode_sigma * ti) * std::sin(2 * M_PI * mode_hz * ti));
  }
  return p;
}

OscillationAnalysis Deviation(const Pair& p) {
  OscillationOptions o;
  o.from_t = 0.5;
  o.amplitude_floor = 1e-3;
  o.min_half_cycles = 6;
  o.max_quiet_at_end_s = 0.3;
  return AnalyseDeviation(p.t, p.perturbed, p.t, p.nominal, o, 0.05);
}

TEST(Deviation, ADecayingOscillationIsNotGrowth) {
  const auto a = Deviation(Responses(0.0, 0.0, 0.2, -0.8, 5.0));
  EXPECT_FALSE(a.growing);
  EXPECT_LT(a.growth_rate_per_s, -0.5);
}

TEST(Deviation, TheNominalsOwnSustainedRippleIsNotGrowth) {
  // A sustained ripple whose amplitude creeps up by 1 %/s (rounding of held
  // gains, a slow Mach change): the test on the signal alone calls it
  // growing; against the nominal response, which carries it too, it is not.
  const Pair p = Responses(0.05, 0.01, 0.02, -1.0, 4.0);
  OscillationOptions alone;
  alone.from_t = 0.5;
  alone.amplitude_floor = 1e-3;
  alone.min_half_cycles = 6;
  alone.max_quiet_at_end_s = 0.3;
  EXPECT_TRUE(AnalyseOscillation(p.t, p.perturbed, alone).growing);
  EXPECT_FALSE(Deviation(p).growing);
  // A perturbed record that is the nominal one exactly has no deviation.
  const Pair same = Responses(0.05, 0.01, 0.0, 0.0, 4.0);
  EXPECT_EQ(Deviation(same).half_cycles, 0);
}

TEST(Deviation, AGrowingDepartureIsGrowthAndReadsItsFrequency) {
  const auto a = Deviation(Responses(0.05, 0.0, 0.01, 0.4, 6.0));
  EXPECT_TRUE(a.growing);
  EXPECT_NEAR(a.growth_rate_per_s, 0.4, 0.05);
  EXPECT_NEAR(a.frequency_hz, 6.0, 0.1);
}

TEST(Deviation, GrowthBelowTheThresholdIsNotGrowth) {
  // 2 %/s is below the 5 %/s the test asks for; 10 %/s is above.
  EXPECT_FALSE(Deviation(Responses(0.0, 0.0, 0.05, 0.02, 6.0)).growing);
  EXPECT_TRUE(Deviation(Responses(0.0, 0.0, 0.05, 0.10, 6.0)).growing);
}

TEST(Deviation, AShorterPerturbedRecordIsComparedWhereItExists) {
  const Pair p = Responses(0.05, 0.0, 0.01, 1.0, 6.0);
  const std::span<const double> t(p.t.data(), 2000), s(p.perturbed.data(), 2000);
  OscillationOptions o;
  o.from_t = 0.5;
  o.amplitude_floor = 1e-3;
  o.min_half_cycles = 6;
  o.max_quiet_at_end_s = 0.3;
  EXPECT_TRUE(AnalyseDeviation(t, s, p.t, p.nominal, o, 0.05).growing);
}

// The episode verdict (AnalyseEnvelopeGrowth on TrailingMean): a 2 s episode
// sampled every 0.01 s whose fin rate holds a step transient (a 3 Hz mode
// decaying at 2.5 /s), a forced spike at every gain change of a policy
// deciding every 10 steps (the actuator's reply to a step of delta_c, two
// samples long, with amplitudes that scatter and creep up as in the
// interval-10 actors' episodes), and optionally a closed-loop mode of the
// given growth.
struct Episode {
  std::vector<double> t, rate;
};
Episode FinRate(double spike_amp, double mode_amp, double mode_sigma, double mode_hz) {
  Episode e;
  for (int i = 0; i <= 200; ++i) {
    const double ti = i * 0.01;
    double r = -1.5 * std::exp(-2.5 * ti) * std::cos(2 * M_PI * 3.0 * ti);
    const int k = i / 10;
    const double scatter = 1.0 + 0.5 * std::sin(2.3 * k) + 0.08 * k;  // creeps up 8 % per decision
    if (i % 10 == 1) r += spike_amp * scatter;
    if (i % 10 == 2) r -= 0.4 * spike_amp * scatter;
    r += mode_amp * std::exp(mode_sigma * ti) * std::sin(2 * M_PI * mode_hz * ti);
    e.t.push_back(ti);
    e.rate.push_back(r);
  }
  return e;
}

OscillationOptions EpisodeOptions() {
  OscillationOptions o;
  o.from_t = 1.0;
  o.amplitude_floor = 1e-2;
  o.min_half_cycles = 6;
  o.max_quiet_at_end_s = 0.3;
  return o;
}

OscillationAnalysis Verdict(const Episode& e, int decision_interval) {
  const std::vector<double> rate = TrailingMean(e.rate, decision_interval);
  return AnalyseEnvelopeGrowth(e.t, rate, EpisodeOptions(), 0.5, 1.5, 0.05);
}

TEST(TrailingMean, WindowOneIsTheSignalAndAPeriodOfATrainIsConstant) {
  const std::vector<double> s = {1, -2, 3, 0.5, 7};
  EXPECT_EQ(TrailingMean(s, 1), s);
  std::vector<double> train;
  for (int i = 0; i < 100; ++i) train.push_back(i % 10 == 1 ? 3.0 : (i % 10 == 2 ? -1.0 : 0.25));
  const std::vector<double> m = TrailingMean(train, 10);
  EXPECT_DOUBLE_EQ(m[0], 0.25);
  EXPECT_DOUBLE_EQ(m[1], (0.25 + 3.0) / 2);
  for (size_t i = 10; i < m.size(); ++i) EXPECT_NEAR(m[i], 0.4, 1e-12) << i;
}

TEST(EnvelopeGrowth, TheSpikesOfGainChangesAreNotInstability) {
  // What the interval-10 actors' episodes looked like (issue 11): the test on
  // the fin rate itself reads the creeping spikes as a growing oscillation.
  const Episode e = FinRate(0.15, 0.0, 0.0, 0.0);
  EXPECT_TRUE(AnalyseOscillation(e.t, e.rate, EpisodeOptions()).growing);
  EXPECT_FALSE(Verdict(e, 10).growing);
  // Without the average (window 1) the early-envelope rule alone also
  // refuses it: the spikes' late envelope stays below the transient's tail.
  EXPECT_FALSE(Verdict(e, 1).growing);
}

TEST(EnvelopeGrowth, ADecayingModeIsNotInstability) {
  const auto a = Verdict(FinRate(0.15, 0.3, -1.0, 4.0), 10);
  EXPECT_FALSE(a.growing);
}

TEST(EnvelopeGrowth, ASustainedRippleIsNotInstability) {
  // A limit-free ripple of constant amplitude: its slope scatters about zero,
  // its late envelope is no larger than its early one.
  const auto a = Verdict(FinRate(0.15, 0.05, 0.0, 4.0), 10);
  EXPECT_FALSE(a.growing);
}

TEST(EnvelopeGrowth, WigglesAtTheFloorAfterALargerTransientAreNotInstability) {
  // The low-q corner: a large decaying swing in the second quarter, then
  // wiggles just above the floor whose amplitudes happen to rise.
  Episode e;
  for (int i = 0; i <= 200; ++i) {
    const double ti = i * 0.01;
    e.t.push_back(ti);
    e.rate.push_back(-0.8 * std::exp(-3.0 * ti) * std::sin(2 * M_PI * 1.2 * ti) +
                     0.006 * std::exp(0.8 * ti) * std::sin(2 * M_PI * 5.0 * ti));
  }
  EXPECT_TRUE(AnalyseOscillation(e.t, e.rate, EpisodeOptions()).growing);
  const auto a = AnalyseEnvelopeGrowth(e.t, e.rate, EpisodeOptions(), 0.5, 1.5, 0.05);
  EXPECT_FALSE(a.growing);
  EXPECT_GT(a.early_envelope, a.late_envelope);
}

TEST(EnvelopeGrowth, UnevenSpikesAfterAMonotoneRecoveryAreNotInstability) {
  // What +-40 % draws of an interval-10 actor at the paper's scenario showed:
  // the transient's tail recovers without oscillating, then a few large gain
  // changes put spikes of uneven size into the fin rate. The decision-interval
  // mean of such a train is a staircase whose steps wiggle above the floor
  // with a positive slope; measured against half the range of the second
  // quarter (not against its half-cycles, of which there are none) it is not
  // growth.
  Episode e;
  for (int i = 0; i <= 200; ++i) {
    const double ti = i * 0.01;
    double r = -0.6 * std::exp(-2.0 * ti);
    const int k = i / 10;
    if (ti >= 1.0 && i % 10 == 1) r += (0.3 + 0.04 * (k - 10)) * (k % 2 ? 0.2 : 1.8);
    e.t.push_back(ti);
    e.rate.push_back(r);
  }
  const std::vector<double> rate = TrailingMean(e.rate, 10);
  EXPECT_TRUE(AnalyseOscillation(e.t, rate, EpisodeOptions()).growing);
  const auto a = AnalyseEnvelopeGrowth(e.t, rate, EpisodeOptions(), 0.5, 1.5, 0.05);
  EXPECT_GT(a.growth_rate_per_s, 0.05);
  EXPECT_FALSE(a.growing);
  EXPECT_GT(a.early_envelope, a.late_envelope);
}

TEST(EnvelopeGrowth, AGrowingModeUnderTheSpikesIsInstability) {
  // A closed-loop mode at 6 Hz growing at 1.5 /s: the decision-interval
  // average keeps it (attenuated by about a half at 6 Hz, which does not
  // change its growth rate) and the verdict flags it.
  const auto a = Verdict(FinRate(0.15, 0.05, 1.5, 6.0), 10);
  EXPECT_TRUE(a.growing);
  EXPECT_NEAR(a.growth_rate_per_s, 1.5, 0.3);
  EXPECT_GT(a.late_envelope, a.early_envelope);
  // So does a slower one at 0.8 /s, at interval 1 without spikes.
  EXPECT_TRUE(Verdict(FinRate(0.0, 0.2, 0.8, 5.0), 1).growing);
}

TEST(EnvelopeGrowth, SlowGrowthBelowTheEarlyEnvelopeIsNotFlagged) {
  // The rule's blind spot (docs/eval.md): a mode growing at 0.3 /s whose late
  // envelope stays below the step transient's tail in the second quarter.
  const auto a = Verdict(FinRate(0.0, 0.1, 0.3, 5.0), 1);
  EXPECT_GT(a.growth_rate_per_s, 0.05);
  EXPECT_LT(a.late_envelope, a.early_envelope);
  EXPECT_FALSE(a.growing);
}

}  // namespace
}  // namespace aeropilot::eval
