// Margins against SPEC's independent computation (constant gains) and the
// baseline's pass/fail, by the nonlinear method and the linear cross-check.
#include <cmath>

#include <gtest/gtest.h>

#include "server/eval/gain_policy.h"
#include "server/eval/margins.h"
#include "server/eval/gain_table.h"
#include "server/sim/episode.h"

namespace aeropilot::eval {
namespace {

const std::string kTable =
    std::string(AEROPILOT_SOURCE_DIR) + "/server/eval/data/baseline_gains.csv";

struct SpecMargins {
  double h, gm_db, pm_deg;
};

TEST(Margins, ConstantGainsLinearCrossCheckMatchesSpec) {
  const ConstantGainPolicy p({1.2, 0.01, 5, -0.25});
  const sim::AirframeModel model;
  for (const SpecMargins& s : {SpecMargins{6000, 15.95, 62.4}, SpecMargins{8000, 18.40, 64.2},
                               SpecMargins{10000, 20.98, 64.8}}) {
    const LinearCrossCheck c = LinearMarginsAtPostStepTrim(p, model, s.h, MarginOptions{}).value();
    EXPECT_TRUE(c.margins.closed_loop_stable);
    EXPECT_NEAR(c.margins.gm_db, s.gm_db, 0.5) << s.h;
    EXPECT_NEAR(c.margins.pm_deg, s.pm_deg, 2.0) << s.h;
  }
}

TEST(Margins, ConstantGainsNonlinearMatchesSpec) {
  const ConstantGainPolicy p({1.2, 0.01, 5, -0.25});
  const MarginOptions o;
  // SPEC: 6 km 16.3 dB, 63.3 deg (32.4 ms at 5.43 Hz); 8 km 19.1 dB, 65.4 deg.
  const HeightMarginResult m6 = ComputeMargins(p, 6000, o);
  EXPECT_TRUE(m6.nominal_stable);
  EXPECT_NEAR(m6.gm_db, 16.3, 0.5);
  EXPECT_NEAR(m6.pm_deg, 63.3, 2.0);
  EXPECT_NEAR(m6.critical_delay_s, 0.0324, 0.0015);
  EXPECT_NEAR(m6.oscillation_hz, 5.43, 0.25);
  const HeightMarginResult m8 = ComputeMargins(p, 8000, o);
  EXPECT_NEAR(m8.gm_db, 19.1, 0.5);
  EXPECT_NEAR(m8.pm_deg, 65.4, 2.0);
}

TEST(Margins, SlowTrimDriftAtTenKilometresIsNotInstability) {
  // SPEC: the fin drifts by several degrees over 3 s at 10 km; a test that
  // reads that as divergence reports a false margin near 1 dB.
  const ConstantGainPolicy p({1.2, 0.01, 5, -0.25});
  const HeightMarginResult m = ComputeMargins(p, 10000, MarginOptions{});
  ASSERT_TRUE(m.nominal_stable);
  const double drift_deg = (m.nominal.delta.back() - m.nominal.delta[100]) * 57.29577951308232;
  EXPECT_LT(drift_deg, -1.0);  // the drift is there ...
  EXPECT_NEAR(m.gm_db, m.linear.margins.gm_db, 1.0);  // ... and not read as instability
  EXPECT_NEAR(m.pm_deg, m.linear.margins.pm_deg, 2.0);
}

TEST(Margins, SettlingWigglesAreNotInstability) {
  // The best single constant vector of docs/baselines.md: at k = 4 its slow
  // settling leaves a few 1e-3 rad/s wiggles in delta_dot that once read as
  // growth (GM 12.0 dB against the linear 15.6 dB).
  const ConstantGainPolicy p({1.096, 0.0092, 8.84, -0.256});
  const HeightMarginResult m = ComputeMargins(p, 6000, MarginOptions{});
  EXPECT_NEAR(m.gm_db, m.linear.margins.gm_db, 1.0);
  EXPECT_NEAR(m.pm_deg, m.linear.margins.pm_deg, 2.0);
}

TEST(Margins, BaselinePassesAtSixEightTenKilometres) {
  const auto p = LoadBaselinePolicy(kTable).value();
  for (double h : {6000.0, 8000.0, 10000.0}) {
    const HeightMarginResult m = ComputeMargins(*p, h, MarginOptions{});
    EXPECT_TRUE(m.gm_pass) << h << ": " << m.gm_db;
    EXPECT_TRUE(m.pm_pass) << h << ": " << m.pm_deg;
    EXPECT_TRUE(m.pm_reliable) << h << ": " << m.pm_unreliable_reason;
    EXPECT_EQ(m.pm_verdict_basis, "nonlinear");
    EXPECT_GT(m.gm_db, 6.0);
    EXPECT_GT(m.pm_deg, 45.0);
    // The two methods agree (SPEC: within 0.1 dB and 0.3 deg for its design).
    EXPECT_NEAR(m.gm_db, m.linear.margins.gm_db, 0.3) << h;
    EXPECT_NEAR(m.pm_deg, m.linear.margins.pm_deg, 0.5) << h;
  }
}

TEST(Margins, UnstableGainsHaveNoMargin) {
  // K_g of the wrong sign: unstable as it stands.
  const ConstantGainPolicy p({1.2, 0.01, 5, 0.25});
  const HeightMarginResult m = ComputeMargins(p, 8000, MarginOptions{});
  EXPECT_FALSE(m.nominal_stable);
  EXPECT_FALSE(m.gm_pass);
  EXPECT_FALSE(m.pm_pass);
  EXPECT_EQ(m.pm_verdict_basis, "nonlinear: unstable without perturbation");
}

TEST(Margins, TheNominalTrialIsTheSimsEpisode) {
  // Same start, same integrator: the unperturbed trial flies exactly what
  // sim::Episode flies with the same gains and substeps.
  const ConstantGainPolicy p({1.2, 0.01, 5, -0.25});
  MarginOptions o;
  const BrokenLoopResponse r = SimulateBrokenLoop(p, sim::AirframeModel{}, 8000, o, {1.0, 0.0});
  ASSERT_FALSE(r.diverged);
  sim::EpisodeConfig c;
  c.alpha0_rad = o.alpha0_rad;
  c.mach0 = o.mach0;
  c.h0_m = 8000;
  c.command_mps2 = o.command_mps2;
  c.substeps = o.substeps;
  c.max_steps = static_cast<int>(r.t.size()) - 1;
  sim::Episode ep;
  ep.Reset(c);
  const double gains[4] = {1.2, 0.01, 5, -0.25};
  for (size_t k = 0; k < r.t.size(); ++k) {
    ASSERT_EQ(ep.Snapshot().az, r.az[k]) << k;
    ASSERT_EQ(ep.state()[sim::kDelta], r.delta[k]) << k;
    if (!ep.done()) ep.Step(gains);
  }
}

// Counts its queries; gains constant.
class CountingPolicy final : public GainPolicy {
 public:
  sim::Gains GainsFor(std::span<const double> obs) const override {
    EXPECT_EQ(obs.size(), 3u);
    ++calls;
    return {1.2, 0.01, 5, -0.25};
  }
  std::string Label() const override { return "counting"; }
  mutable int calls = 0;
};

TEST(Margins, ThePolicyIsAskedOncePerDecision) {
  for (int interval : {1, 7, 10}) {
    const CountingPolicy p;
    MarginOptions o;
    o.decision_interval = interval;
    const BrokenLoopResponse r = SimulateBrokenLoop(p, sim::AirframeModel{}, 8000, o, {1.0, 0.0});
    const int steps = static_cast<int>(r.t.size()) - 1;
    EXPECT_EQ(p.calls, (steps + interval - 1) / interval) << interval;
  }
}

TEST(Margins, NoTrimNoLinearCrossCheck) {
  // K_A = 0: the integrator never sees a_z, there is no steady pull-up.
  const ConstantGainPolicy p({1.2, 0.0, 5, -0.25});
  const auto c = LinearMarginsAtPostStepTrim(p, sim::AirframeModel{}, 8000, MarginOptions{});
  EXPECT_EQ(c.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(c.status().message(), "closed-loop trim: K_A = 0 has no steady pull-up");
  const HeightMarginResult m = ComputeMargins(p, 8000, MarginOptions{});
  EXPECT_FALSE(m.linear_ok);
  EXPECT_EQ(m.linear_error, "closed-loop trim: K_A = 0 has no steady pull-up");
}

// A height's result as ComputeMargins leaves it before the verdict.
HeightMarginResult Measured(double pm_deg, double f_hz, bool oscillated, double linear_delay_s) {
  HeightMarginResult r;
  r.pm_deg = pm_deg;
  r.oscillation_hz = f_hz;
  r.critical_delay_s = pm_deg / (360.0 * f_hz);
  r.pm_frequency_from_oscillation = oscillated;
  r.linear_ok = true;
  r.linear.margins.pm_deg = 37.2;
  r.linear.margins.critical_delay_s = linear_delay_s;
  return r;
}

TEST(PhaseMarginVerdict, AReliableNonlinearPmDecides) {
  HeightMarginResult r = Measured(62.5, 5.53, true, 0.0314);
  JudgePhaseMargin(MarginOptions{}, &r);
  EXPECT_TRUE(r.pm_reliable);
  EXPECT_TRUE(r.pm_pass);
  EXPECT_EQ(r.pm_verdict_basis, "nonlinear");
  EXPECT_EQ(r.pm_unreliable_reason, "");
}

TEST(PhaseMarginVerdict, AJustStableRunThatDidNotOscillateIsFlagged) {
  // The frequency of a PM of 50 deg came from a run without a sustained
  // oscillation: not counted; the linear 37.2 deg decides, and fails.
  HeightMarginResult r = Measured(50.0, 4.0, false, 50.0 / (360.0 * 4.0));
  JudgePhaseMargin(MarginOptions{}, &r);
  EXPECT_FALSE(r.pm_reliable);
  EXPECT_FALSE(r.pm_pass);
  EXPECT_EQ(r.pm_verdict_basis,
            "linear (nonlinear PM unreliable: its frequency was not read from an oscillating run)");
}

TEST(PhaseMarginVerdict, MoreThan180DegreesOrDisagreeingDelaysAreFlagged) {
  HeightMarginResult r = Measured(241.0, 9.0, true, 241.0 / (360.0 * 9.0));
  JudgePhaseMargin(MarginOptions{}, &r);
  EXPECT_FALSE(r.pm_reliable);
  EXPECT_EQ(r.pm_unreliable_reason, "it exceeds 180 deg");
  EXPECT_FALSE(r.pm_pass);  // linear 37.2 deg
  HeightMarginResult d = Measured(60.0, 4.0, true, 3.0 * 60.0 / (360.0 * 4.0));
  JudgePhaseMargin(MarginOptions{}, &d);
  EXPECT_FALSE(d.pm_reliable);
  EXPECT_EQ(d.pm_unreliable_reason,
            "the nonlinear and linear critical delays differ by a factor 3 (> 2)");
  d.linear_ok = false;  // nothing to fall back on
  d.pm_unreliable_reason.clear();
  d.pm_deg = 200;
  JudgePhaseMargin(MarginOptions{}, &d);
  EXPECT_FALSE(d.pm_pass);
  EXPECT_EQ(d.pm_verdict_basis,
            "none (nonlinear PM unreliable: it exceeds 180 deg; no linear cross-check)");
}

TEST(Margins, StopsWhenAsked) {
  const ConstantGainPolicy p({1.2, 0.01, 5, -0.25});
  std::atomic<bool> stop{true};
  int trials = 0;
  ComputeMargins(p, 8000, MarginOptions{}, &stop, [&] { ++trials; });
  EXPECT_LE(trials, 1);  // only the nominal run
}

}  // namespace
}  // namespace aeropilot::eval
