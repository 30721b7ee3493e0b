// Scanner geometry: directions and tilts, coil maps, B1+, shim, gradient nonlinearity.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "pmc/core/error.hpp"
#include "pmc/phantoms/phantom.hpp"
#include "pmc/phantoms/scanner.hpp"

namespace pp = pmc::phantoms;
using V = Eigen::Vector3d;

namespace {
constexpr double kRad2Deg = 180 / std::numbers::pi;
double angle_deg(const V& a, const V& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) * kRad2Deg;
}
}  // namespace

TEST(Scanner, NominalDirections) {
  const auto g = pp::ScannerGeometry::defaults();
  EXPECT_LT((g.b0_direction() - V(0, 0, 1)).norm(), 1e-15);
  EXPECT_LT((g.gravity_direction() - V(0, -1, 0)).norm(), 1e-15);
  EXPECT_NEAR(g.larmor_hz_per_ppm(), 127.73, 0.01);
  EXPECT_EQ(g.coils.size(), 8u);
}

TEST(Scanner, TiltsAreHonoured) {
  auto g = pp::ScannerGeometry::defaults();
  g.b0_tilt_deg = 0.1;
  g.b0_tilt_azimuth_deg = 30;
  g.gravity_tilt_deg = 0.2;
  const V b0 = g.b0_direction(), grav = g.gravity_direction();
  EXPECT_NEAR(b0.norm(), 1, 1e-15);
  EXPECT_NEAR(grav.norm(), 1, 1e-15);
  EXPECT_NEAR(angle_deg(b0, V::UnitZ()), 0.1, 1e-9);
  // Tilted about the XY axis at azimuth 30°, so B0 leans perpendicular to it.
  EXPECT_NEAR(b0.dot(V(std::cos(30 / kRad2Deg), std::sin(30 / kRad2Deg), 0)), 0, 1e-15);
  // Gravity leaves the YZ plane by exactly its tilt and keeps pointing down.
  EXPECT_NEAR(std::asin(std::abs(grav.x())) * kRad2Deg, 0.2, 1e-9);
  EXPECT_LT(grav.y(), -0.99);
  EXPECT_NEAR(grav.z(), 0, 1e-15);
}

TEST(Scanner, CoilMapsSmoothAndNonZeroOverThePineapple) {
  const auto g = pp::ScannerGeometry::defaults();
  const pp::Phantom ph = pp::make_phantom("pineapple");
  const pp::Grid3 grid = pp::Grid3::centred({48, 30, 30}, V(4, 4, 4), V(15, 0, 0));
  for (int c = 0; c < int(g.coils.size()); ++c) {
    double min_mag = 1e9, max_mag = 0, max_step = 0;
    for (int k = 1; k < grid.n[2]; ++k)
      for (int j = 1; j < grid.n[1]; ++j)
        for (int i = 1; i < grid.n[0]; ++i) {
          const V x = grid.position_mm(i, j, k);
          if (ph.label_at(x) == 0) continue;
          const auto s = g.coil_sensitivity(c, x);
          min_mag = std::min(min_mag, std::abs(s));
          max_mag = std::max(max_mag, std::abs(s));
          // Smooth: neighbours 4 mm apart differ by a small fraction of the map's peak.
          for (const V& d : {V(4, 0, 0), V(0, 4, 0), V(0, 0, 4)})
            max_step = std::max(max_step, std::abs(g.coil_sensitivity(c, x - d) - s));
        }
    EXPECT_GT(min_mag, 0.005 * max_mag) << "coil " << c;
    EXPECT_LT(max_step, 0.25 * max_mag) << "coil " << c;
  }
}

TEST(Scanner, LoopFieldOnAxisMatchesTheTextbook) {
  // On the axis of a loop of radius a: B(z)/B(0) = a³/(a²+z²)^{3/2}, along the normal; B1− = B_t/2.
  pp::ScannerGeometry g;
  pp::CoilElement c;
  c.centre_mm = V::Zero();
  c.normal = V::UnitX();
  c.radius_mm = 40;
  g.coils = {c};
  for (double z : {0.0, 10.0, 40.0, 120.0}) {
    const double expected = std::pow(40.0, 3) / std::pow(40.0 * 40 + z * z, 1.5);
    EXPECT_NEAR(std::abs(g.coil_sensitivity(0, V(z, 0, 0))), 0.5 * expected, 1e-12) << z;
  }
  // Off axis the closed form must be continuous as ρ → 0.
  EXPECT_NEAR(std::abs(g.coil_sensitivity(0, V(10, 1e-7, 0))),
              std::abs(g.coil_sensitivity(0, V(10, 0, 0))), 1e-9);
  EXPECT_THROW(g.coil_sensitivity(1, V::Zero()), pmc::Error);
}

TEST(Scanner, CoilPhasesDiffer) {
  const auto g = pp::ScannerGeometry::defaults();
  const V x(10, 5, 3);
  for (std::size_t a = 0; a < g.coils.size(); ++a)
    for (std::size_t b = a + 1; b < g.coils.size(); ++b)
      EXPECT_GT(std::abs(std::arg(g.coil_sensitivity(int(a), x)) -
                         std::arg(g.coil_sensitivity(int(b), x))),
                1e-3);
}

TEST(Scanner, B1AndShimWithinStatedRanges) {
  const auto g = pp::ScannerGeometry::defaults();
  const pp::Phantom ph = pp::make_phantom("pineapple");
  const pp::Grid3 grid = pp::Grid3::centred({40, 26, 26}, V(5, 5, 5), V(15, 0, 0));
  double b1_lo = 9, b1_hi = 0, shim_max = 0;
  for (int k = 0; k < grid.n[2]; ++k)
    for (int j = 0; j < grid.n[1]; ++j)
      for (int i = 0; i < grid.n[0]; ++i) {
        const V x = grid.position_mm(i, j, k);
        // The body (|x| ≤ 75 mm); the crown tip reaches 0.80 at x ≈ 107 mm.
        if (ph.label_at(x) == 0 || std::abs(x.x()) > 75) continue;
        b1_lo = std::min(b1_lo, g.b1_scale(x));
        b1_hi = std::max(b1_hi, g.b1_scale(x));
        shim_max = std::max(shim_max, std::abs(g.shim_residual_hz(x)));
      }
  EXPECT_GT(b1_lo, 0.85);
  EXPECT_LT(b1_hi, 1.05);
  EXPECT_LT(b1_hi - b1_lo, 0.2);
  EXPECT_GT(b1_hi - b1_lo, 0.05);
  EXPECT_GT(shim_max, 1.0);
  EXPECT_LT(shim_max, 10.0);
}

TEST(Scanner, GradientNonlinearityIdealWhenZeroDefaultTwoMmAndSmooth) {
  auto g = pp::ScannerGeometry::defaults();
  EXPECT_NEAR(g.gradnl_displacement_mm(V(100, 0, 0)).x(), 2.0,
              1e-12);  // simulated only with effect gradnl
  g.gradnl_strength = 0;
  EXPECT_EQ(g.gradnl_displacement_mm(V(50, 40, 30)), V::Zero());
  g.gradnl_strength = 1.0;
  EXPECT_NEAR(g.gradnl_displacement_mm(V(100, 0, 0)).x(), 1.0, 1e-12);
  EXPECT_LT(g.gradnl_displacement_mm(V(5, 5, 5)).norm(), 1e-3);
  EXPECT_THROW(pp::ScannerGeometry::defaults(0), pmc::Error);
}
