#include "server/eval/pole_placement.h"

#include <algorithm>
#include <array>
#include <cmath>

#include <Eigen/Dense>

namespace aeropilot::eval {
namespace {

using Mat3 = Eigen::Matrix3d;

// Coefficients (c2, c1, c0) of det(sI - m) = s^3 + c2 s^2 + c1 s + c0.
std::array<double, 3> Characteristic(const Mat3& m) {
  const double c2 = -m.trace();
  const double c1 = m(0, 0) * m(1, 1) - m(0, 1) * m(1, 0) + m(0, 0) * m(2, 2) -
                    m(0, 2) * m(2, 0) + m(1, 1) * m(2, 2) - m(1, 2) * m(2, 1);
  const double c0 = -m.determinant();
  return {c2, c1, c0};
}

// The actuator-free closed loop in states (alpha, q, z = K_g x_I), with
// delta = z - K_g q, u2 = K_g K_I K_A and u3 = K_g K_I: for fixed K_g the
// matrix is affine in (u2, u3), and so is its characteristic polynomial.
Mat3 DesignMatrix(const ShortPeriodModel& sp, double k_g, double u2, double u3) {
  Mat3 m;
  m << sp.z_alpha, sp.z_q - sp.z_delta * k_g, sp.z_delta,  //
      sp.m_alpha, sp.m_q - sp.m_delta * k_g, sp.m_delta,   //
      -u2 * sp.az_alpha, -u2 * (sp.az_q - sp.az_delta * k_g) - u3, -u2 * sp.az_delta;
  return m;
}

struct Solution {
  double u2 = 0, u3 = 0, residual = 0;
  bool ok = false;
};

// For a given K_g: (u2, u3) matching c2 and c1; the residual is c0's error.
Solution SolveForKg(const ShortPeriodModel& sp, double k_g, const std::array<double, 3>& want) {
  const auto p0 = Characteristic(DesignMatrix(sp, k_g, 0, 0));
  const auto p2 = Characteristic(DesignMatrix(sp, k_g, 1, 0));
  const auto p3 = Characteristic(DesignMatrix(sp, k_g, 0, 1));
  Eigen::Matrix2d j;
  j << p2[0] - p0[0], p3[0] - p0[0], p2[1] - p0[1], p3[1] - p0[1];
  const Eigen::Vector2d rhs(want[0] - p0[0], want[1] - p0[1]);
  Solution s;
  if (std::abs(j.determinant()) < 1e-300) return s;
  const Eigen::Vector2d u = j.partialPivLu().solve(rhs);
  s.u2 = u(0);
  s.u3 = u(1);
  s.residual = p0[2] + (p2[2] - p0[2]) * s.u2 + (p3[2] - p0[2]) * s.u3 - want[2];
  s.ok = std::isfinite(s.residual);
  return s;
}

}  // namespace

std::array<double, 3> ActuatorFreeCharacteristic(const ShortPeriodModel& sp,
                                                 const sim::Gains& g) {
  return Characteristic(DesignMatrix(sp, g.k_g, g.k_g * g.k_i * g.k_a, g.k_g * g.k_i));
}

std::vector<sim::Gains> PlacePoles(const ShortPeriodModel& sp, const sim::ActuatorParams& act,
                                   const PoleTarget& t, double k_g_max) {
  const double p = 1.0 / t.real_pole_tau_s;
  const double w = t.omega_n;
  const std::array<double, 3> want = {p + 2.0 * t.zeta * w, 2.0 * t.zeta * w * p + w * w,
                                      p * w * w};
  // Scan K_g on a logarithmic grid over [-k_g_max, -k_g_max 1e-4] for sign
  // changes of the residual, then bisect each.
  const int n = 400;
  const double lo = std::log(k_g_max * 1e-4), hi = std::log(k_g_max);
  std::vector<sim::Gains> out;
  double kg_prev = -std::exp(lo);
  Solution s_prev = SolveForKg(sp, kg_prev, want);
  for (int i = 1; i <= n; ++i) {
    const double kg = -std::exp(lo + (hi - lo) * i / n);
    const Solution s = SolveForKg(sp, kg, want);
    if (s.ok && s_prev.ok && (s.residual > 0) != (s_prev.residual > 0)) {
      double a = kg_prev, b = kg;
      double fa = s_prev.residual;
      for (int it = 0; it < 100; ++it) {
        const double m = 0.5 * (a + b);
        const double fm = SolveForKg(sp, m, want).residual;
        if ((fm > 0) == (fa > 0)) {
          a = m;
          fa = fm;
        } else {
          b = m;
        }
      }
      const double k_g = 0.5 * (a + b);
      const Solution r = SolveForKg(sp, k_g, want);
      sim::Gains g;
      g.k_g = k_g;
      g.k_i = r.u3 / k_g;
      g.k_a = r.u2 / r.u3;
      // A residual that changes sign through a pole of the solve is no root.
      const auto got = ActuatorFreeCharacteristic(sp, g);
      bool placed = true;
      for (int c = 0; c < 3; ++c) {
        if (!(std::abs(got[c] - want[c]) <= 1e-6 * std::max(1.0, std::abs(want[c])))) {
          placed = false;
        }
      }
      if (placed && g.k_a > 0 && g.k_i > 0) {
        const BrokenLoop loop = MakeBrokenLoop(sp, act, g);
        if (MaxRealEigenvalue(loop, 1.0) < 0) {
          g.k_dc = 1.0 / ClosedLoopDcGain(loop, 1.0);
          if (std::isfinite(g.k_dc) && g.k_dc > 0) out.push_back(g);
        }
      }
    }
    kg_prev = kg;
    s_prev = s;
  }
  return out;
}

}  // namespace aeropilot::eval
