#include "server/eval/linear_model.h"

#include <cmath>
#include <complex>
#include <limits>

#include <Eigen/Dense>

#include "server/sim/atmosphere.h"
#include "server/sim/constants.h"

namespace aeropilot::eval {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

sim::AirframeRates RatesAt(const sim::AirframeModel& m, double alpha, double q, double theta,
                           double mach, double h, double delta) {
  return sim::AirframeDerivatives(m, alpha, q, theta, mach, h, delta);
}

// delta with q_dot = 0 at (alpha, mach, h); q_dot is affine in delta.
double MomentTrimDelta(const sim::AirframeModel& m, double alpha, double mach, double h) {
  const double qd0 = RatesAt(m, alpha, 0, alpha, mach, h, 0.0).q_dot;
  const double qd1 = RatesAt(m, alpha, 0, alpha, mach, h, 1.0).q_dot;
  return -qd0 / (qd1 - qd0);
}

// Complex frequency response G(jw) = c (jw I - a)^-1 b.
std::complex<double> FrequencyResponse(const BrokenLoop& loop, double w) {
  using CMat = Eigen::Matrix<std::complex<double>, 5, 5>;
  using CVec = Eigen::Matrix<std::complex<double>, 5, 1>;
  CMat m = -loop.a.cast<std::complex<double>>();
  for (int i = 0; i < 5; ++i) m(i, i) += std::complex<double>(0.0, w);
  const CVec x = m.partialPivLu().solve(loop.b.cast<std::complex<double>>());
  return (loop.c.cast<std::complex<double>>() * x)(0, 0);
}

// The loop transfer seen from the broken point, L = -G (closed loop 1 + k L = 0).
std::complex<double> LoopTransfer(const BrokenLoop& loop, double w) {
  return -FrequencyResponse(loop, w);
}

// Bisection on log w for a sign change of f between w_lo and w_hi.
template <typename F>
double RefineCrossing(F f, double w_lo, double w_hi) {
  double f_lo = f(w_lo);
  for (int i = 0; i < 60; ++i) {
    const double w_mid = std::sqrt(w_lo * w_hi);
    const double f_mid = f(w_mid);
    if ((f_mid > 0) == (f_lo > 0)) {
      w_lo = w_mid;
      f_lo = f_mid;
    } else {
      w_hi = w_mid;
    }
  }
  return std::sqrt(w_lo * w_hi);
}

}  // namespace

TrimPoint TrimAtAlpha(const sim::AirframeModel& model, double alpha, double mach, double h) {
  TrimPoint t;
  t.alpha = alpha;
  t.q = 0.0;
  t.mach = mach;
  t.h = h;
  t.delta = MomentTrimDelta(model, alpha, mach, h);
  t.az = RatesAt(model, alpha, 0.0, alpha, mach, h, t.delta).az;
  return t;
}

absl::StatusOr<TrimPoint> TrimClosedLoop(
    const sim::AirframeModel& model, const std::function<sim::Gains(double alpha)>& gains_at,
    double az_cmd, double mach, double h) {
  // For a candidate alpha: delta from the moment trim, q from alpha_dot = 0
  // (alpha_dot is q plus terms free of q), hence a_z = V q; the residual is
  // the integrator's input K_A (K_DC a_zc - a_z) - q.
  auto state_at = [&](double alpha) {
    TrimPoint t;
    t.alpha = alpha;
    t.mach = mach;
    t.h = h;
    t.delta = MomentTrimDelta(model, alpha, mach, h);
    t.q = -RatesAt(model, alpha, 0.0, alpha, mach, h, t.delta).alpha_dot;
    t.az = RatesAt(model, alpha, t.q, alpha, mach, h, t.delta).az;
    return t;
  };
  // K_A = 0 has no steady pull-up: the residual is then NaN, which ends the
  // scan below (no sign change compares true) and is reported after it.
  bool k_a_zero = false;
  auto residual = [&](double alpha) {
    const TrimPoint t = state_at(alpha);
    const sim::Gains g = gains_at(alpha);
    if (g.k_a == 0.0) {
      k_a_zero = true;
      return std::numeric_limits<double>::quiet_NaN();
    }
    return g.k_a * (g.k_dc * az_cmd - t.az) - t.q;
  };
  auto no_pull_up = [] {
    return absl::FailedPreconditionError("closed-loop trim: K_A = 0 has no steady pull-up");
  };
  const double step = 0.25 * sim::kDegToRad;
  const double limit = 80.0 * sim::kDegToRad;
  // Scan outwards from alpha = 0 on both sides and take the sign change
  // nearest to zero (the trim the step response reaches first).
  const double r0 = residual(0.0);
  if (k_a_zero) return no_pull_up();
  if (r0 == 0.0) return state_at(0.0);
  for (double a = step; a <= limit; a += step) {
    for (double dir : {1.0, -1.0}) {
      const double lo = dir * (a - step), hi = dir * a;
      const bool changes_sign = (residual(hi) > 0) != (residual(lo) > 0);
      if (k_a_zero) return no_pull_up();
      if (changes_sign) {
        double x0 = lo, x1 = hi;
        double f0 = residual(x0);
        for (int i = 0; i < 80; ++i) {
          const double xm = 0.5 * (x0 + x1);
          const double fm = residual(xm);
          if ((fm > 0) == (f0 > 0)) {
            x0 = xm;
            f0 = fm;
          } else {
            x1 = xm;
          }
        }
        if (k_a_zero) return no_pull_up();
        return state_at(0.5 * (x0 + x1));
      }
    }
  }
  return absl::FailedPreconditionError("closed-loop trim: no trim within |alpha| <= 80 deg");
}

ShortPeriodModel Linearise(const sim::AirframeModel& model, const TrimPoint& t) {
  const double e = 1e-6;
  auto rates = [&](double da, double dq, double dd) {
    // theta is held at the trim (alpha perturbations move gamma).
    return RatesAt(model, t.alpha + da, t.q + dq, t.alpha, t.mach, t.h, t.delta + dd);
  };
  ShortPeriodModel sp;
  const auto ap = rates(e, 0, 0), am = rates(-e, 0, 0);
  const auto qp = rates(0, e, 0), qm = rates(0, -e, 0);
  const auto dp = rates(0, 0, e), dm = rates(0, 0, -e);
  const double s = 0.5 / e;
  sp.z_alpha = (ap.alpha_dot - am.alpha_dot) * s;
  sp.z_q = (qp.alpha_dot - qm.alpha_dot) * s;
  sp.z_delta = (dp.alpha_dot - dm.alpha_dot) * s;
  sp.m_alpha = (ap.q_dot - am.q_dot) * s;
  sp.m_q = (qp.q_dot - qm.q_dot) * s;
  sp.m_delta = (dp.q_dot - dm.q_dot) * s;
  sp.az_alpha = (ap.az - am.az) * s;
  sp.az_q = (qp.az - qm.az) * s;
  sp.az_delta = (dp.az - dm.az) * s;
  return sp;
}

BrokenLoop MakeBrokenLoop(const ShortPeriodModel& sp, const sim::ActuatorParams& act,
                          const sim::Gains& g) {
  BrokenLoop l;
  l.a.setZero();
  l.b.setZero();
  l.c.setZero();
  l.az_row.setZero();
  l.b_cmd.setZero();
  const double w = act.omega_rad_s;
  l.a.row(0) << sp.z_alpha, sp.z_q, sp.z_delta, 0, 0;
  l.a.row(1) << sp.m_alpha, sp.m_q, sp.m_delta, 0, 0;
  l.a.row(2) << 0, 0, 0, 1, 0;
  l.a.row(3) << 0, 0, -w * w, -2.0 * act.zeta * w, 0;
  // x_I_dot = K_I (K_A (-a_z) - q) in perturbations.
  l.a.row(4) << -g.k_i * g.k_a * sp.az_alpha, -g.k_i * g.k_a * sp.az_q - g.k_i,
      -g.k_i * g.k_a * sp.az_delta, 0, 0;
  l.b(3) = w * w;
  l.c << 0, -g.k_g, 0, 0, g.k_g;
  l.az_row << sp.az_alpha, sp.az_q, sp.az_delta, 0, 0;
  l.b_cmd(4) = g.k_i * g.k_a;
  return l;
}

double MaxRealEigenvalue(const BrokenLoop& loop, double k) {
  const Eigen::Matrix<double, 5, 5> a = loop.a + k * loop.b * loop.c;
  const Eigen::EigenSolver<Eigen::Matrix<double, 5, 5>> es(a, /*computeEigenvectors=*/false);
  return es.eigenvalues().real().maxCoeff();
}

LinearMarginResult ComputeLinearMargins(const BrokenLoop& loop) {
  LinearMarginResult r;
  r.closed_loop_stable = MaxRealEigenvalue(loop, 1.0) < 0.0;
  r.gm_db = kInf;
  r.critical_delay_s = kInf;
  const int n = 600;
  const double w_min = 0.05, w_max = 5000.0;
  const double ratio = std::pow(w_max / w_min, 1.0 / (n - 1));
  double w_prev = w_min;
  std::complex<double> l_prev = LoopTransfer(loop, w_prev);
  double best_k = kInf;
  for (int i = 1; i < n; ++i) {
    const double w = w_prev * ratio;
    const std::complex<double> l = LoopTransfer(loop, w);
    // Phase crossover: L crosses the negative real axis; gain 1/|L| puts it on -1.
    if ((l.imag() > 0) != (l_prev.imag() > 0) && (l.real() < 0 || l_prev.real() < 0)) {
      const double wc =
          RefineCrossing([&](double x) { return LoopTransfer(loop, x).imag(); }, w_prev, w);
      const std::complex<double> lc = LoopTransfer(loop, wc);
      if (lc.real() < 0) {
        const double k = 1.0 / std::abs(lc);
        if (k > 1.0 && k < best_k) {
          best_k = k;
          r.phase_crossover_rad_s = wc;
        }
      }
    }
    // Gain crossover: |L| = 1; the delay that rotates L onto -1 there.
    if ((std::abs(l) > 1) != (std::abs(l_prev) > 1)) {
      const double wc = RefineCrossing(
          [&](double x) { return std::log(std::abs(LoopTransfer(loop, x))); }, w_prev, w);
      const double pm_deg = 180.0 + std::arg(LoopTransfer(loop, wc)) * sim::kRadToDeg;
      double lag = std::fmod(pm_deg, 360.0);
      if (lag <= 0) lag += 360.0;
      const double delay = lag * sim::kDegToRad / wc;
      if (delay < r.critical_delay_s) {
        r.critical_delay_s = delay;
        r.gain_crossover_rad_s = wc;
        r.pm_deg = lag > 180.0 ? lag - 360.0 : lag;
      }
    }
    w_prev = w;
    l_prev = l;
  }
  if (std::isfinite(best_k)) r.gm_db = 20.0 * std::log10(best_k);
  return r;
}

double ClosedLoopDcGain(const BrokenLoop& loop, double k_dc) {
  const Eigen::Matrix<double, 5, 5> a = loop.a + loop.b * loop.c;
  const Eigen::Matrix<double, 5, 1> x = -a.partialPivLu().solve(loop.b_cmd * k_dc);
  return (loop.az_row * x)(0, 0);
}

}  // namespace aeropilot::eval
