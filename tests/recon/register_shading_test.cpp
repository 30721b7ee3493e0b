// Registration under a smooth multiplicative field fixed in the SCANNER frame
// (docs/registration.md): the receive-coil sum-of-squares shading does not move with the object, so
// plain mean squares is pulled towards zero motion; RegistrationIntensity::kFlatten must not be.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <vector>

#include <Eigen/Geometry>

#include "pmc/recon/register.hpp"
#include "register_test_phantom.hpp"

using namespace pmc_register_test;  // NOLINT: the tests' shared phantom

namespace {

// Sum of squares of 8 loop-like sensitivities 1 / (1 + (r/60 mm)²) on a ring of radius 130 mm
// about the scanner z axis, with unequal gains (real arrays are never balanced): bright at the
// object's surface near the strong coils, about 3× dimmer in the middle.
double coil_shading(const Eigen::Vector3d& x_mm) {
  double sos = 0;
  for (int c = 0; c < 8; ++c) {
    const double phi = 2.0 * std::numbers::pi * c / 8.0;
    const Eigen::Vector3d centre(130.0 * std::cos(phi), 130.0 * std::sin(phi), 0.0);
    const double gain = 1.0 + 0.6 * std::cos(phi - 0.7);
    const double s = gain / (1.0 + (x_mm - centre).squaredNorm() / (60.0 * 60.0));
    sos += s * s;
  }
  return std::sqrt(sos);
}

void shade(Image3& img) {
  for (int k = 0; k < img.n[2]; ++k)
    for (int j = 0; j < img.n[1]; ++j)
      for (int i = 0; i < img.n[0]; ++i)
        img.at(i, j, k) = static_cast<float>(static_cast<double>(img.at(i, j, k)) *
                                             coil_shading(img.position_mm(i, j, k)));
}

struct Errors {
  double rotation_deg, angle_deg, axis_deg;
};

Errors errors_of(const pmc::recon::RegistrationResult& r, const RigidPose& truth) {
  const auto t = pmc::recon::axis_angle_of(truth.R_scanner);
  return {rotation_error_deg(r.pose, truth), std::abs(r.rotation.angle_deg - t.angle_deg),
          angle_between_deg(r.rotation.axis, t.axis)};
}

TEST(RegisterShading, FlatteningRemovesTheScannerFixedCoilShadingBias) {
  const RigidPose truth = make_pose(22, {-0.3, 0.36, -0.88}, {1.5, -1.0, 0.8});
  Pair p = make_pair(truth, kCoarse);
  shade(p.fixed);
  shade(p.moving);
  pmc::recon::RegistrationSettings s;
  const Errors plain = errors_of(pmc::recon::register_images(p.fixed, p.moving, s), truth);
  s.intensity = pmc::recon::RegistrationIntensity::kFlatten;
  const auto r = pmc::recon::register_images(p.fixed, p.moving, s);
  const Errors flat = errors_of(r, truth);
  std::cout << "  shaded: plain rotation error " << plain.rotation_deg << " deg (angle "
            << plain.angle_deg << ", axis " << plain.axis_deg << "), flattened "
            << flat.rotation_deg << " deg (angle " << flat.angle_deg << ", axis " << flat.axis_deg
            << ")\n";
  // The field is a real trap for the old behaviour ...
  EXPECT_GT(plain.rotation_deg, 1.0);
  // ... and flattening meets the effects-off accuracy class of the 2×2×4 mm tests.
  EXPECT_LT(flat.rotation_deg, 0.2);
  EXPECT_LT(flat.angle_deg, 0.2);
  EXPECT_LT(flat.axis_deg, 1.0);
  EXPECT_LT((r.translation_mm - truth.t_scanner_mm).norm(), 0.3);
}

}  // namespace
