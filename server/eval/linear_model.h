// Short-period linearisation of the airframe about a trim and the three-loop
// loop broken at the actuator input: the classical model behind the baseline
// design and the linear margin cross-check.
#pragma once

#include <functional>

#include <Eigen/Core>

#include "absl/status/statusor.h"
#include "server/sim/airframe.h"
#include "server/sim/autopilot.h"

namespace aeropilot::eval {

// A trimmed flight condition (theta = alpha, i.e. gamma = 0, at the instant
// of linearisation). Mach and h are frozen in the short-period model.
struct TrimPoint {
  double alpha = 0, q = 0, delta = 0, mach = 3, h = 10000;
  double az = 0;  // normal acceleration at the trim [m/s^2]
};

// Partial derivatives of the short-period rates and of a_z at a trim:
//   alpha_dot = z_alpha alpha + z_q q + z_delta delta
//   q_dot     = m_alpha alpha + m_q q + m_delta delta
//   a_z       = az_alpha alpha + az_q q + az_delta delta
struct ShortPeriodModel {
  double z_alpha = 0, z_q = 0, z_delta = 0;
  double m_alpha = 0, m_q = 0, m_delta = 0;
  double az_alpha = 0, az_q = 0, az_delta = 0;
};

// Moment trim at a given alpha: q = 0 and delta such that q_dot = 0.
TrimPoint TrimAtAlpha(const sim::AirframeModel& model, double alpha, double mach, double h);

// The steady pull-up the closed loop settles into after a step a_zc at
// frozen (Mach, h): alpha_dot = q_dot = 0 and the integrator at rest,
// a_z = K_DC a_zc - q / K_A. `gains_at(alpha)` gives the gains in effect at
// that alpha (gain-scheduled policies); it is iterated to a fixed point.
// FAILED_PRECONDITION if no trim exists within |alpha| <= 80 deg (or K_A = 0
// somewhere on the way: no steady pull-up).
absl::StatusOr<TrimPoint> TrimClosedLoop(
    const sim::AirframeModel& model, const std::function<sim::Gains(double alpha)>& gains_at,
    double az_cmd, double mach, double h);

// Central differences about the trim (exact to rounding for terms affine in
// q and delta).
ShortPeriodModel Linearise(const sim::AirframeModel& model, const TrimPoint& trim);

// The loop broken at the actuator input u: states (alpha, q, delta,
// delta_dot, x_I); c = K_g (x_I - q) is the autopilot's fin command, and the
// closed loop is u = k c (k = 1 nominally). a_z perturbations only: the
// constant command drops out.
struct BrokenLoop {
  Eigen::Matrix<double, 5, 5> a;
  Eigen::Matrix<double, 5, 1> b;
  Eigen::Matrix<double, 1, 5> c;
  // a_z = az_row * x, and the command's entry into x_I_dot per unit K_DC a_zc.
  Eigen::Matrix<double, 1, 5> az_row;
  Eigen::Matrix<double, 5, 1> b_cmd;
};
BrokenLoop MakeBrokenLoop(const ShortPeriodModel& sp, const sim::ActuatorParams& act,
                          const sim::Gains& gains);

// Largest real part of the closed-loop eigenvalues with loop gain k.
double MaxRealEigenvalue(const BrokenLoop& loop, double k);

// Classical margins of the loop transfer L(s) = -c (sI - a)^-1 b, found on a
// logarithmic frequency grid and refined by bisection.
struct LinearMarginResult {
  bool closed_loop_stable = false;   // at k = 1
  double gm_db = 0;                  // +inf if no phase crossover destabilises
  double pm_deg = 0;                 // at the crossover with the smallest critical delay
  double phase_crossover_rad_s = 0;  // 0 if none
  double gain_crossover_rad_s = 0;   // 0 if none
  double critical_delay_s = 0;       // pm / crossover; +inf if none
};
LinearMarginResult ComputeLinearMargins(const BrokenLoop& loop);

// a_z / a_zc at DC of the closed loop (k = 1) for the loop's gains, whose
// K_DC multiplies the command. Requires a stable closed loop.
double ClosedLoopDcGain(const BrokenLoop& loop, double k_dc);

}  // namespace aeropilot::eval
