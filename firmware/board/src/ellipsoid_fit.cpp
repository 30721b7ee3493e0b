// GCC 12 reports false -Wmaybe-uninitialized inside Eigen's AVX-512 GEMM kernels instantiated here.
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include "pmc/board/ellipsoid_fit.hpp"

#include <Eigen/Dense>
#include <cmath>
#include <string>

#include "pmc/core/error.hpp"

namespace pmc::board {
namespace {

void validate(const std::vector<Eigen::Vector3d>& p, const std::string& what) {
  if (p.size() < 9)
    throw bad_input(what + ": ellipsoid fit needs at least 9 samples, got " +
                    std::to_string(p.size()));
  for (std::size_t i = 0; i < p.size(); ++i)
    if (!p[i].allFinite())
      throw bad_input(what + ": sample " + std::to_string(i) + " is not finite");
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& x : p) mean += x;
  mean /= double(p.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& x : p) cov += (x - mean) * (x - mean).transpose();
  const Eigen::Vector3d ev = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(cov).eigenvalues();
  if (!(ev(0) > 1e-8 * ev(2)))
    throw bad_input(
        what + ": the " + std::to_string(p.size()) +
        " samples are coplanar (or collinear); turn the device through more orientations");
}

// The 10 quadric coefficients (a b c f g h p q r d) for ax²+by²+cz²+2fyz+2gxz+2hxy+2px+2qy+2rz+d =
// 0.
Eigen::Matrix<double, 10, 1> li_griffiths(const std::vector<Eigen::Vector3d>& p,
                                          const std::string& what) {
  Eigen::Matrix<double, 10, 10> s = Eigen::Matrix<double, 10, 10>::Zero();
  for (const auto& x : p) {
    Eigen::Matrix<double, 10, 1> d;
    d << x(0) * x(0), x(1) * x(1), x(2) * x(2), 2 * x(1) * x(2), 2 * x(0) * x(2), 2 * x(0) * x(1),
        2 * x(0), 2 * x(1), 2 * x(2), 1;
    s += d * d.transpose();
  }
  const Eigen::Matrix<double, 6, 6> s11 = s.topLeftCorner<6, 6>();
  const Eigen::Matrix<double, 6, 4> s12 = s.topRightCorner<6, 4>();
  const Eigen::Matrix<double, 4, 4> s22 = s.bottomRightCorner<4, 4>();
  Eigen::Matrix<double, 6, 6> c = Eigen::Matrix<double, 6, 6>::Zero();  // constraint, k = 4
  c.topLeftCorner<3, 3>() << -1, 1, 1, 1, -1, 1, 1, 1, -1;
  c.bottomRightCorner<3, 3>().diagonal().setConstant(-4);
  const auto s22_lu = s22.fullPivLu();
  if (!s22_lu.isInvertible()) throw bad_input(what + ": degenerate samples (no ellipsoid fits)");
  const Eigen::Matrix<double, 6, 6> e = c.inverse() * (s11 - s12 * s22_lu.solve(s12.transpose()));
  const Eigen::EigenSolver<Eigen::Matrix<double, 6, 6>> es(e);
  // The ellipsoid is the eigenvector with a positive constraint 4J − I² (Li & Griffiths: exactly
  // one); selecting by the constraint's sign also works for noiseless data, whose eigenvalue is 0.
  int best = -1;
  double best_c = 0;
  for (int i = 0; i < 6; ++i) {
    if (std::abs(es.eigenvalues()(i).imag()) > 1e-9 * (1 + std::abs(es.eigenvalues()(i).real())))
      continue;
    const Eigen::Matrix<double, 6, 1> u = es.eigenvectors().col(i).real().normalized();
    const double cu = u.dot(c * u);
    if (cu > best_c) {
      best_c = cu;
      best = i;
    }
  }
  if (best < 0) throw bad_input(what + ": no ellipsoid fits the samples");
  Eigen::Matrix<double, 6, 1> v1 = es.eigenvectors().col(best).real();
  Eigen::Matrix<double, 10, 1> v;
  v.head<6>() = v1;
  v.tail<4>() = -s22_lu.solve(s12.transpose() * v1);
  return v;
}

}  // namespace

EllipsoidFit fit_ellipsoid(const std::vector<Eigen::Vector3d>& points, const std::string& what) {
  validate(points, what);
  // Condition the problem: centre and scale the data, fit, then map back.
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& x : points) mean += x;
  mean /= double(points.size());
  double scale = 0;
  for (const auto& x : points) scale += (x - mean).squaredNorm();
  scale = std::sqrt(scale / double(points.size()));
  std::vector<Eigen::Vector3d> u;
  u.reserve(points.size());
  for (const auto& x : points) u.push_back((x - mean) / scale);
  const auto v = li_griffiths(u, what);
  Eigen::Matrix3d a;
  a << v(0), v(5), v(4), v(5), v(1), v(3), v(4), v(3), v(2);
  const Eigen::Vector3d lin(v(6), v(7), v(8));
  const Eigen::Vector3d centre_u = -a.ldlt().solve(lin);
  const double k = centre_u.dot(a * centre_u) - v(9);
  Eigen::Matrix3d q = a / k;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eq(q);
  if (!(eq.eigenvalues().minCoeff() > 0))
    throw bad_input(what + ": the fitted quadric is not an ellipsoid");
  EllipsoidFit fit;
  fit.samples = points.size();
  fit.centre = mean + centre_u * scale;
  fit.shape = q / (scale * scale);
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(fit.shape);
  fit.transform =
      es.eigenvectors() * es.eigenvalues().cwiseSqrt().asDiagonal() * es.eigenvectors().transpose();
  double ss = 0;
  for (const auto& x : points) ss += std::pow((fit.transform * (x - fit.centre)).norm() - 1.0, 2);
  fit.residual_rms = std::sqrt(ss / double(points.size()));
  return fit;
}

}  // namespace pmc::board
