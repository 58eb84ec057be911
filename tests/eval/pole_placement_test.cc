// The baseline design at a grid point: the closed-loop poles sit where they
// were placed and the DC gain is one, both checked through the simulator's
// own closed-loop ODE rather than the design's matrices.
#include <algorithm>
#include <cmath>
#include <complex>
#include <vector>

#include <Eigen/Dense>
#include <gtest/gtest.h>

#include "server/eval/baseline_design.h"
#include "server/eval/linear_model.h"
#include "server/eval/pole_placement.h"
#include "server/sim/closed_loop.h"
#include "server/sim/constants.h"

namespace aeropilot::eval {
namespace {

using sim::kAlpha, sim::kQ, sim::kDelta, sim::kDeltaDot, sim::kXi;

// Eigenvalues of the Jacobian of sim::ClosedLoopDerivative in (alpha, q,
// delta, delta_dot, x_I) at `x` (Mach, h and theta frozen).
std::vector<std::complex<double>> ClosedLoopPoles(const sim::AirframeModel& m,
                                                  const sim::PlantState& x,
                                                  const sim::Gains& g) {
  sim::ControlInput u;
  u.gains = g;
  u.az_cmd = 0.0;
  const int idx[5] = {kAlpha, kQ, kDelta, kDeltaDot, kXi};
  Eigen::Matrix<double, 5, 5> j;
  for (int c = 0; c < 5; ++c) {
    const double e = 1e-7;
    sim::PlantState xp = x, xm = x;
    xp[idx[c]] += e;
    xm[idx[c]] -= e;
    const auto dp = sim::ClosedLoopDerivative(m, xp, u), dm = sim::ClosedLoopDerivative(m, xm, u);
    for (int r = 0; r < 5; ++r) j(r, c) = (dp[idx[r]] - dm[idx[r]]) / (2 * e);
  }
  Eigen::EigenSolver<Eigen::Matrix<double, 5, 5>> es(j);
  std::vector<std::complex<double>> out;
  for (int i = 0; i < 5; ++i) out.push_back(es.eigenvalues()(i));
  return out;
}

double Nearest(const std::vector<std::complex<double>>& poles, std::complex<double> p) {
  double best = 1e300;
  for (auto q : poles) best = std::min(best, std::abs(q - p));
  return best;
}

TEST(PolePlacement, PolesWhereDesignedThroughTheSimulatorOde) {
  sim::AirframeModel model;
  for (double alpha_deg : {0.0, 12.0}) {
    const TrimPoint trim = TrimAtAlpha(model, alpha_deg * sim::kDegToRad, 3.0, 8000.0);
    const PoleTarget target{0.3, 0.7, 18.0};
    const auto sols = PlacePoles(Linearise(model, trim), model.actuator, target);
    ASSERT_FALSE(sols.empty()) << alpha_deg;
    const sim::Gains g = sols.front();
    EXPECT_GT(g.k_a, 0);
    EXPECT_GT(g.k_i, 0);
    EXPECT_LT(g.k_g, 0);
    // The design ignores the actuator: with a very fast one the loop's poles
    // must approach the placed ones.
    sim::AirframeModel fast = model;
    fast.actuator.omega_rad_s = 5000.0;
    sim::PlantState x{};
    x[kAlpha] = trim.alpha;
    x[sim::kTheta] = trim.alpha;
    x[sim::kMach] = 3.0;
    x[sim::kH] = 8000.0;
    x[kDelta] = trim.delta;
    x[kXi] = trim.delta / g.k_g;  // delta_c = delta at q = 0
    const auto poles = ClosedLoopPoles(fast, x, g);
    const double wn = target.omega_n, zeta = target.zeta;
    const std::complex<double> pair(-zeta * wn, wn * std::sqrt(1 - zeta * zeta));
    EXPECT_LT(Nearest(poles, {-1.0 / 0.3, 0.0}), 0.05) << alpha_deg;
    EXPECT_LT(Nearest(poles, pair), 0.02 * wn) << alpha_deg;
    EXPECT_LT(Nearest(poles, std::conj(pair)), 0.02 * wn) << alpha_deg;
  }
}

TEST(PolePlacement, UnitDcGainOfTheNonlinearTrim) {
  // Perturbing the command about the alpha = 0 trim moves the closed loop's
  // steady a_z by the same amount (the design's K_DC).
  sim::AirframeModel model;
  const BaselineDesignSpec spec;
  const GainTableRow row = DesignAtPoint(model, 0.0, 3.0, 10000.0, spec);
  ASSERT_TRUE(row.meets_margins);
  const auto gains = [&](double) { return row.gains; };
  const TrimPoint a = TrimClosedLoop(model, gains, 1.0, 3.0, 10000.0).value();
  const TrimPoint b = TrimClosedLoop(model, gains, 3.0, 3.0, 10000.0).value();
  EXPECT_NEAR((b.az - a.az) / 2.0, 1.0, 2e-3);
}

TEST(PolePlacement, DesignMeetsItsMarginsAndIsTheFastest) {
  sim::AirframeModel model;
  const BaselineDesignSpec spec;
  const GainTableRow row = DesignAtPoint(model, 8.0, 3.0, 6000.0, spec);
  ASSERT_TRUE(row.meets_margins);
  EXPECT_GE(row.gm_db, spec.min_gm_db);
  EXPECT_GE(row.pm_deg, spec.min_pm_deg);
  // A slightly faster pair breaks the phase margin.
  const ShortPeriodModel sp = Linearise(model, TrimAtAlpha(model, 8 * sim::kDegToRad, 3.0, 6000));
  const auto faster = PlacePoles(sp, model.actuator, {0.3, 0.7, row.omega_n_rad_s + 0.1});
  ASSERT_FALSE(faster.empty());
  EXPECT_LT(ComputeLinearMargins(MakeBrokenLoop(sp, model.actuator, faster.front())).pm_deg,
            spec.min_pm_deg);
}

TEST(LinearModel, GainMarginIsWhereAnEigenvalueCrosses) {
  sim::AirframeModel model;
  const sim::Gains g{1.2, 0.01, 5, -0.25};
  const TrimPoint t = TrimClosedLoop(model, [&](double) { return g; }, 100.0, 3.0, 6000.0).value();
  const BrokenLoop loop = MakeBrokenLoop(Linearise(model, t), model.actuator, g);
  const LinearMarginResult m = ComputeLinearMargins(loop);
  ASSERT_TRUE(m.closed_loop_stable);
  const double k = std::pow(10.0, m.gm_db / 20.0);
  EXPECT_LT(MaxRealEigenvalue(loop, 0.99 * k), 0.0);
  EXPECT_GT(MaxRealEigenvalue(loop, 1.01 * k), 0.0);
}

}  // namespace
}  // namespace aeropilot::eval
