#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <random>

#include "pmc/board/ellipsoid_fit.hpp"
#include "pmc/core/error.hpp"

namespace pmc::board {
namespace {

// Points on x = c + L·u (u on the unit sphere), noise relative to the mean radius.
std::vector<Eigen::Vector3d> ellipsoid_points(const Eigen::Matrix3d& l, const Eigen::Vector3d& c,
                                              int n, double rel_noise, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0, 1);
  const double r = std::cbrt(std::abs(l.determinant()));
  std::vector<Eigen::Vector3d> p;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d u = Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
    p.push_back(c + l * u + rel_noise * r * Eigen::Vector3d(g(rng), g(rng), g(rng)));
  }
  return p;
}

TEST(EllipsoidFit, KnownEllipsoidWithOnePercentNoise) {
  Eigen::Matrix3d l;
  l << 1.10, 0.05, -0.03, 0.02, 0.92, 0.04, -0.06, 0.01, 1.03;
  l *= 9.8;
  const Eigen::Vector3d c(0.6, -0.4, 0.9);
  const auto fit = fit_ellipsoid(ellipsoid_points(l, c, 500, 0.01, 4));
  // True quadric: (x−c)ᵀ(L Lᵀ)⁻¹(x−c) = 1.
  const Eigen::Matrix3d q_true = (l * l.transpose()).inverse();
  const double r = std::cbrt(l.determinant());
  EXPECT_LT((fit.centre - c).norm() / r, 0.01);
  EXPECT_LT((fit.shape - q_true).norm() / q_true.norm(), 0.01);
  EXPECT_NEAR(fit.residual_rms, 0.01 * std::sqrt(1.0), 0.005);  // the noise shows as the residual
  // The transform maps the ellipsoid onto the unit sphere and is symmetric.
  EXPECT_LT((fit.transform - fit.transform.transpose()).norm(), 1e-9);
}

TEST(EllipsoidFit, ExactSphereWithoutNoise) {
  const auto fit = fit_ellipsoid(
      ellipsoid_points(Eigen::Matrix3d::Identity() * 3.0, {0.1, 0.2, -0.3}, 50, 0, 5));
  EXPECT_LT((fit.centre - Eigen::Vector3d(0.1, 0.2, -0.3)).norm(), 1e-9);
  EXPECT_LT(fit.residual_rms, 1e-9);
}

void expect_error(const std::vector<Eigen::Vector3d>& p, const std::string& needle) {
  try {
    fit_ellipsoid(p, "mag");
    FAIL() << "no error for " << needle;
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kBadInput);
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("mag"), std::string::npos) << e.what();
  }
}

TEST(EllipsoidFit, BadInputs) {
  auto p = ellipsoid_points(Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero(), 8, 0.01, 6);
  expect_error(p, "at least 9 samples, got 8");
  std::vector<Eigen::Vector3d> plane;
  for (int i = 0; i < 100; ++i) plane.push_back({std::cos(i * 0.3), std::sin(i * 0.3), 0.5});
  expect_error(plane, "coplanar");
  p = ellipsoid_points(Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero(), 100, 0.01, 7);
  p[42].y() = std::nan("");
  expect_error(p, "sample 42 is not finite");
}

}  // namespace
}  // namespace pmc::board
