#include "server/sim/reference_filter.h"

#include <Eigen/Dense>
#include <unsupported/Eigen/MatrixFunctions>

namespace aeropilot::sim {

ReferenceFilter::ReferenceFilter(double dt, const ReferenceModel& m) {
  // Controllable canonical form of (b1 s + b0) / (a2 s^2 + a1 s + a0).
  Eigen::Matrix2d a;
  a << 0.0, 1.0, -m.den0 / m.den2, -m.den1 / m.den2;
  const Eigen::Vector2d b(0.0, 1.0);
  c_ = {m.num0 / m.den2, m.num1 / m.den2};

  // Exact zero-order hold: exp([[A, B], [0, 0]] dt) = [[Ad, Bd], [0, 1]].
  Eigen::Matrix3d aug = Eigen::Matrix3d::Zero();
  aug.topLeftCorner<2, 2>() = a * dt;
  aug.topRightCorner<2, 1>() = b * dt;
  const Eigen::Matrix3d e = aug.exp();
  ad_ = {e(0, 0), e(0, 1), e(1, 0), e(1, 1)};
  bd_ = {e(0, 2), e(1, 2)};
}

double ReferenceFilter::Step(double u) {
  const double x0 = ad_[0] * x_[0] + ad_[1] * x_[1] + bd_[0] * u;
  const double x1 = ad_[2] * x_[0] + ad_[3] * x_[1] + bd_[1] * u;
  x_ = {x0, x1};
  return output();
}

}  // namespace aeropilot::sim
