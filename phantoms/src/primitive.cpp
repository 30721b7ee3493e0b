// Primitives: membership and the analytic Fourier transform of their indicator functions.
// Pose: x = c + M u with M = R·diag(a), so FT(k) = |det M|·exp(-i2πk·c)·F_unit(Mᵀk).
#include <cmath>
#include <numbers>

#include "pmc/phantoms/phantom.hpp"
#include "shapes.hpp"

namespace pmc::phantoms {
namespace {

constexpr double kTwoPi = 2.0 * std::numbers::pi;

// (sin z − z cos z)/z³; the direct form loses ~3ε/z² to cancellation, so below z = 1 the
// Maclaurin series Σ_{n≥1} (−1)^{n+1} 2n z^{2n−2}/(2n+1)! is used (12 terms: error < 1e-19).
double ball_kernel(double z) {
  if (z < 1.0) {
    const double z2 = z * z;
    double term = 1.0 / 3.0;  // n = 1
    double sum = term;
    for (int n = 2; n <= 12; ++n) {
      // ratio term_n/term_{n-1} = −z²·n/((n−1)(2n)(2n+1))
      term *= -z2 * n / ((n - 1.0) * (2.0 * n) * (2.0 * n + 1.0));
      sum += term;
    }
    return sum;
  }
  return (std::sin(z) - z * std::cos(z)) / (z * z * z);
}

// J1(w)/w; series Σ (−1)^m (w/2)^{2m} / (2·m!(m+1)!) below w = 1.
double jinc_kernel(double w) {
  if (w < 1.0) {
    const double q = 0.25 * w * w;
    double term = 0.5;
    double sum = term;
    for (int m = 1; m <= 12; ++m) {
      term *= -q / (double(m) * (m + 1.0));
      sum += term;
    }
    return sum;
  }
  return std::cyl_bessel_j(1.0, w) / w;
}

// sin(u)/u with its series below |u| = 0.5 (continuous to rounding at the switch).
double sinc_kernel(double u) {
  const double a = std::abs(u);
  if (a < 0.5) {
    const double u2 = u * u;
    double term = 1.0;
    double sum = term;
    for (int n = 1; n <= 10; ++n) {
      term *= -u2 / ((2.0 * n) * (2.0 * n + 1.0));
      sum += term;
    }
    return sum;
  }
  return std::sin(u) / u;
}

// FT of the unit shape at frequency q (cycles per unit length).
double unit_fourier(ShapeKind kind, const Eigen::Vector3d& q) {
  switch (kind) {
    case ShapeKind::kEllipsoid:
      return 4.0 * std::numbers::pi * ball_kernel(kTwoPi * q.norm());
    case ShapeKind::kCylinder: {
      const double rho = std::hypot(q.x(), q.y());
      // disk of radius 1: 2π·J1(2πρ)/(2πρ); axial extent [-1,1]: 2·sinc(2π q_z)
      return kTwoPi * jinc_kernel(kTwoPi * rho) * 2.0 * sinc_kernel(kTwoPi * q.z());
    }
    case ShapeKind::kBox:
      return 8.0 * sinc_kernel(kTwoPi * q.x()) * sinc_kernel(kTwoPi * q.y()) *
             sinc_kernel(kTwoPi * q.z());
  }
  return 0.0;
}

}  // namespace

Eigen::Vector3d unit_coordinates(const Primitive& p, const Eigen::Vector3d& x_mm) {
  return (p.R_object_from_local.transpose() * (x_mm - p.centre_mm)).cwiseQuotient(p.semi_axes_mm);
}

bool Primitive::contains(const Eigen::Vector3d& x_mm) const {
  return unit_contains(kind, unit_coordinates(*this, x_mm));
}

std::complex<double> Primitive::fourier(const Eigen::Vector3d& k_per_mm) const {
  const Eigen::Vector3d q = semi_axes_mm.cwiseProduct(R_object_from_local.transpose() * k_per_mm);
  const double det = std::abs(semi_axes_mm.prod() * R_object_from_local.determinant());
  const double phase = -kTwoPi * k_per_mm.dot(centre_mm);
  return det * unit_fourier(kind, q) * std::polar(1.0, phase);
}

double Primitive::volume_mm3() const {
  const double abc = std::abs(semi_axes_mm.prod());
  switch (kind) {
    case ShapeKind::kEllipsoid:
      return 4.0 / 3.0 * std::numbers::pi * abc;
    case ShapeKind::kCylinder:
      return 2.0 * std::numbers::pi * abc;
    case ShapeKind::kBox:
      return 8.0 * abc;
  }
  return 0.0;
}

Eigen::AlignedBox3d Primitive::bounds_mm() const {
  // Half-extent along object axis i of R·diag(a)·(unit shape): ellipsoid sqrt(Σ_j M_ij²);
  // box Σ_j |M_ij|; cylinder: disk part sqrt(M_i0²+M_i1²) + |M_i2|.
  const Eigen::Matrix3d M = R_object_from_local * semi_axes_mm.asDiagonal();
  Eigen::Vector3d half;
  for (int i = 0; i < 3; ++i) {
    const Eigen::Vector3d r = M.row(i).transpose();
    switch (kind) {
      case ShapeKind::kEllipsoid:
        half[i] = r.norm();
        break;
      case ShapeKind::kBox:
        half[i] = r.cwiseAbs().sum();
        break;
      case ShapeKind::kCylinder:
        half[i] = std::hypot(r.x(), r.y()) + std::abs(r.z());
        break;
    }
  }
  return Eigen::AlignedBox3d(centre_mm - half, centre_mm + half);
}

}  // namespace pmc::phantoms
