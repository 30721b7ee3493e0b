#pragma once
// Ellipsoid fit by Li & Griffiths (2004): constrained least squares of the general quadric with
// 4J − I² = 1, which guarantees an ellipsoid (for ones not more than 2:1 elongated). The result
// maps the fitted ellipsoid onto the unit sphere: x_cal = transform·(x − centre), transform the
// symmetric square root of the quadric — a fit cannot see a rotation of the sensor axes.
#include <Eigen/Core>
#include <vector>

namespace pmc::board {

struct EllipsoidFit {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  Eigen::Matrix3d transform = Eigen::Matrix3d::Identity();  // symmetric positive definite
  Eigen::Matrix3d shape = Eigen::Matrix3d::Identity();      // Q: (x−c)ᵀQ(x−c) = 1
  double residual_rms = 0;  // RMS of |transform·(x − centre)| − 1 over the points (unit radius)
  std::size_t samples = 0;
};

// Throws pmc::Error (bad input) naming `what` for fewer than 9 points, non-finite values,
// coplanar points or data no ellipsoid fits.
EllipsoidFit fit_ellipsoid(const std::vector<Eigen::Vector3d>& points,
                           const std::string& what = "points");

}  // namespace pmc::board
