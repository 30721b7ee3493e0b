// Analytic Fourier transforms of the primitives against 1D quadrature of their radial/axial
// integrals, their behaviour at k → 0, and the pose formula.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "pmc/phantoms/phantom.hpp"

namespace pp = pmc::phantoms;
using V = Eigen::Vector3d;

namespace {
constexpr double kPi = std::numbers::pi;

// Composite Gauss–Legendre (5 points) of f on [a,b] with n panels.
template <class F>
double integrate(F f, double a, double b, int n = 2000) {
  static const double x[5] = {-0.9061798459386640, -0.5384693101056831, 0.0, 0.5384693101056831,
                              0.9061798459386640};
  static const double w[5] = {0.2369268850561891, 0.4786286704993665, 0.5688888888888889,
                              0.4786286704993665, 0.2369268850561891};
  double sum = 0, h = (b - a) / n;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < 5; ++j) sum += 0.5 * h * w[j] * f(a + h * (i + 0.5) + 0.5 * h * x[j]);
  return sum;
}

pp::Primitive unit(pp::ShapeKind kind) {
  pp::Primitive p;
  p.kind = kind;
  return p;
}

double sinc(double u) { return u == 0 ? 1.0 : std::sin(u) / u; }
}  // namespace

TEST(PrimitiveFourier, UnitBallMatchesRadialQuadrature) {
  const auto ball = unit(pp::ShapeKind::kEllipsoid);
  for (double q : {1e-6, 0.05, 0.159, 0.16, 0.3, 1.0, 2.7, 9.3}) {
    const double ref =
        integrate([&](double r) { return 4 * kPi * r * r * sinc(2 * kPi * q * r); }, 0, 1);
    const auto got = ball.fourier(V(q, 0, 0) / std::sqrt(1.0));
    EXPECT_NEAR(got.real(), ref, 1e-12 * (4 * kPi / 3)) << "q=" << q;
    EXPECT_NEAR(got.imag(), 0, 1e-14);
  }
}

TEST(PrimitiveFourier, UnitCylinderMatchesQuadrature) {
  const auto cyl = unit(pp::ShapeKind::kCylinder);
  for (V k : {V(0.01, 0.02, 0.0), V(0.3, -0.2, 0.1), V(0.0, 0.15, 0.9), V(1.7, 0.4, -2.2),
              V(0.1, 0.05, 0.04)}) {
    const double rho = std::hypot(k.x(), k.y());
    const double disk = integrate(
        [&](double r) { return 2 * kPi * r * std::cyl_bessel_j(0.0, 2 * kPi * rho * r); }, 0, 1);
    const double axial = integrate([&](double z) { return std::cos(2 * kPi * k.z() * z); }, -1, 1);
    EXPECT_NEAR(cyl.fourier(k).real(), disk * axial, 1e-11 * 2 * kPi) << k.transpose();
  }
}

TEST(PrimitiveFourier, UnitBoxMatchesQuadrature) {
  const auto box = unit(pp::ShapeKind::kBox);
  const V k(0.2, -0.7, 0.03);
  double ref = 1;
  for (int a = 0; a < 3; ++a)
    ref *= integrate([&](double x) { return std::cos(2 * kPi * k[a] * x); }, -1, 1);
  EXPECT_NEAR(box.fourier(k).real(), ref, 1e-12 * 8);
}

TEST(PrimitiveFourier, ZeroFrequencyIsTheVolume) {
  for (auto kind : {pp::ShapeKind::kEllipsoid, pp::ShapeKind::kCylinder, pp::ShapeKind::kBox}) {
    pp::Primitive p = unit(kind);
    p.semi_axes_mm = V(30, 20, 10);
    p.R_object_from_local = Eigen::AngleAxisd(0.7, V(1, 2, 3).normalized()).toRotationMatrix();
    p.centre_mm = V(5, -7, 11);
    EXPECT_NEAR(p.fourier(V::Zero()).real(), p.volume_mm3(), 1e-12 * p.volume_mm3());
    EXPECT_NEAR(std::abs(p.fourier(V(1e-9, -2e-9, 1e-9))), p.volume_mm3(), 1e-12 * p.volume_mm3());
  }
}

// Each kernel switches from its series to the closed form at argument 1 (ball, jinc) or 0.5
// (sinc); the two sides must agree to 1e-10 relative across the switch.
TEST(PrimitiveFourier, ContinuousAcrossSeriesSwitch) {
  const double eps = 1e-12;
  auto rel = [](std::complex<double> a, std::complex<double> b) {
    return std::abs(a - b) / std::abs(a);
  };
  const auto ball = unit(pp::ShapeKind::kEllipsoid);
  const double q1 = 1.0 / (2 * kPi);
  EXPECT_LT(rel(ball.fourier(V(q1 * (1 - eps), 0, 0)), ball.fourier(V(q1 * (1 + eps), 0, 0))),
            1e-10);
  const auto cyl = unit(pp::ShapeKind::kCylinder);
  EXPECT_LT(rel(cyl.fourier(V(q1 * (1 - eps), 0, 0.3)), cyl.fourier(V(q1 * (1 + eps), 0, 0.3))),
            1e-10);
  const double q05 = 0.5 / (2 * kPi);
  EXPECT_LT(rel(cyl.fourier(V(0.2, 0, q05 * (1 - eps))), cyl.fourier(V(0.2, 0, q05 * (1 + eps)))),
            1e-10);
  const auto box = unit(pp::ShapeKind::kBox);
  EXPECT_LT(
      rel(box.fourier(V(q05 * (1 - eps), 0.1, 0.2)), box.fourier(V(q05 * (1 + eps), 0.1, 0.2))),
      1e-10);
}

// Pose: translating multiplies by exp(−i2πk·c); rotating the shape rotates its transform.
TEST(PrimitiveFourier, PoseFormula) {
  pp::Primitive p = unit(pp::ShapeKind::kCylinder);
  p.semi_axes_mm = V(12, 7, 30);
  const V k(0.013, -0.021, 0.008);
  const auto f0 = p.fourier(k);
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.9, V(-1, 2, 0.5).normalized()).toRotationMatrix();
  pp::Primitive q = p;
  q.R_object_from_local = R;
  q.centre_mm = V(10, 20, -30);
  const auto expected = f0 * std::polar(1.0, -2 * kPi * (R * k).dot(q.centre_mm));
  EXPECT_LT(std::abs(q.fourier(R * k) - expected), 1e-12 * std::abs(f0));
  // Direct check of the scaling: an ellipsoid's FT at k equals the unit ball's at diag(a)k times
  // abc.
  pp::Primitive e = unit(pp::ShapeKind::kEllipsoid);
  e.semi_axes_mm = V(3, 4, 5);
  EXPECT_NEAR(e.fourier(k).real(),
              60.0 * unit(pp::ShapeKind::kEllipsoid).fourier(e.semi_axes_mm.cwiseProduct(k)).real(),
              1e-12);
}

TEST(PrimitiveContains, PosedShapes) {
  pp::Primitive p = unit(pp::ShapeKind::kCylinder);
  p.semi_axes_mm = V(10, 10, 40);
  p.R_object_from_local =
      Eigen::AngleAxisd(kPi / 2, V::UnitY()).toRotationMatrix();  // local z → object −x... or +x
  p.centre_mm = V(5, 0, 0);
  EXPECT_TRUE(p.contains(V(5 + 39, 0, 0)));
  EXPECT_TRUE(p.contains(V(5 - 39, 9, 0)));
  EXPECT_FALSE(p.contains(V(5 + 41, 0, 0)));
  EXPECT_FALSE(p.contains(V(5, 0, 11)));
  pp::Primitive b = unit(pp::ShapeKind::kBox);
  b.semi_axes_mm = V(1, 2, 3);
  EXPECT_TRUE(b.contains(V(0.99, -1.99, 2.99)));
  EXPECT_FALSE(b.contains(V(0.99, -2.01, 0)));
  const auto box = p.bounds_mm();
  EXPECT_NEAR(box.max().x(), 45, 1e-9);
  EXPECT_NEAR(box.max().z(), 10, 1e-9);
}
