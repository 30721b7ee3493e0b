// Registration acceptance: a pineapple-like ellipsoid set rasterised analytically at known poses
// (each voxel's sub-samples mapped through the inverse pose — no image resampling), at the real
// anisotropic voxels, registered back; errors checked in the scanner frame.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>
#include <thread>
#include <vector>

#include <Eigen/Geometry>

#include "pmc/core/error.hpp"
#include "pmc/recon/compare.hpp"
#include "pmc/recon/register.hpp"
#include "register_test_phantom.hpp"

using namespace pmc_register_test;  // NOLINT: the tests' shared phantom

namespace {

struct Case {
  double scale;  // phantom size (1 = 150 mm long); 0.5 keeps the real-voxel volumes small
  Eigen::Vector3d spacing_mm;
  RigidPose truth;
  double half_fov_x_mm =
      0;  // > 0: crop X to ±this (only for rotations about X: both images lose the same part)
};

void expect_recovers(const Case& c, double angle_tol_deg, double axis_tol_deg,
                     const pmc::recon::RegistrationSettings& s = {}) {
  const auto blobs = pineapple_like(c.scale);
  auto n = fov_voxels(blobs, c.truth, c.spacing_mm);
  if (c.half_fov_x_mm > 0)
    n[0] = 2 * static_cast<int>(std::ceil(c.half_fov_x_mm / c.spacing_mm.x()));
  const Image3 grid = centred_grid(n, c.spacing_mm);
  const Image3 fixed = rasterise(blobs, grid, RigidPose{});
  const Image3 moving = rasterise(blobs, grid, c.truth);
  const auto r = pmc::recon::register_images(fixed, moving, s);
  const auto truth = pmc::recon::axis_angle_of(c.truth.R_scanner);
  // The rotation error itself (angle of R_regᵀ·R_true) and the reported angle/axis.
  const double err_deg =
      pmc::recon::axis_angle_of(r.pose.R_scanner.transpose() * c.truth.R_scanner).angle_deg;
  EXPECT_NEAR(r.rotation.angle_deg, truth.angle_deg, angle_tol_deg) << r.stop_condition;
  EXPECT_LT(err_deg, angle_tol_deg + 0.05);
  EXPECT_LT(angle_between_deg(r.rotation.axis, truth.axis), axis_tol_deg)
      << "reg axis " << r.rotation.axis.transpose() << " true " << truth.axis.transpose();
  EXPECT_LT((r.translation_mm - c.truth.t_scanner_mm).norm(), 0.1 * c.spacing_mm.minCoeff() + 0.05)
      << "reg t " << r.translation_mm.transpose() << " true " << c.truth.t_scanner_mm.transpose();
  EXPECT_GE(r.rotation.quaternion_wxyz[0], 0.0);
  // The resampled moving image is the fixed image again, up to trilinear interpolation across
  // 4 mm slices (a wrong direction or frame gives NRMSE > 0.3).
  const double back_nrmse = pmc::recon::nrmse(r.resampled, fixed, pmc::recon::object_mask(fixed));
  EXPECT_LT(back_nrmse, 0.1);
  std::cout << "  grid " << grid.n[0] << "x" << grid.n[1] << "x" << grid.n[2] << ": angle "
            << r.rotation.angle_deg << " (true " << truth.angle_deg << "), rotation error "
            << err_deg << " deg, axis error " << angle_between_deg(r.rotation.axis, truth.axis)
            << " deg, " << r.iterations << " iterations, resampled NRMSE " << back_nrmse << "\n";
}

const Eigen::Vector3d kHalfRes{1.4, 1.4, 4.0};

// An axis with large x and y components: reporting in LPS instead of the scanner frame would flip
// them (P·R(a)·P = R(P·a) with P = diag(−1,−1,1)), a > 100° axis error.
TEST(Register, AxisIsReportedInTheScannerFrameAt30DegHalfResolution) {
  expect_recovers({1.0, kHalfRes, make_pose(30, {1, 2, 3}, {3.0, -2.0, 1.5})}, 0.1, 1.0);
}

TEST(Register, Oblique30DegAtRealVoxels07x07x4) {
  expect_recovers({1.0, {0.7, 0.7, 4.0}, make_pose(30, {-0.6, 0.3, 0.74}, {-1.2, 2.1, 0.8})}, 0.1,
                  1.0);
}

TEST(Register, Oblique20DegAtRealVoxels07x07x2) {
  expect_recovers({0.5, {0.7, 0.7, 2.0}, make_pose(20, {0.3, -0.5, 0.81}, {1.0, 0.5, -1.5})}, 0.1,
                  1.0);
}

TEST(Register, Roll10DegAboutLongAxisAtRealVoxels) {
  expect_recovers({1.0, {0.7, 0.7, 4.0}, make_pose(10, {1, 0, 0}, {0.0, -0.7, 0.3}), 40.0}, 0.3,
                  1.0);
}

}  // namespace

namespace {

TEST(Register, TranslationModeRecoversAShiftAndReportsNoRotation) {
  const RigidPose truth{Eigen::Matrix3d::Identity(), {4.3, -2.7, 3.1}};
  const Pair p = make_pair(truth, kCoarse);
  pmc::recon::RegistrationSettings s;
  s.mode = pmc::recon::RegistrationMode::kTranslation;
  const auto r = pmc::recon::register_images(p.fixed, p.moving, s);
  EXPECT_EQ(r.rotation.angle_deg, 0.0);
  EXPECT_LT((r.translation_mm - truth.t_scanner_mm).norm(), 0.1) << r.translation_mm.transpose();
}

TEST(Register, MattesMutualInformationHandlesAnIntensityRemap) {
  const RigidPose truth = make_pose(20, {0.5, 0.4, -0.77}, {-2.0, 1.0, 2.5});
  Pair p = make_pair(truth, kCoarse);
  for (auto& v : p.moving.data) v = v > 0 ? 0.3f + 2.0f * v * v : 0.0f;  // monotone, non-linear
  pmc::recon::RegistrationSettings s;
  s.metric = pmc::recon::RegistrationMetric::kMattesMutualInformation;
  const auto r = pmc::recon::register_images(p.fixed, p.moving, s);
  std::cout << "  Mattes MI rotation error " << rotation_error_deg(r.pose, truth) << " deg\n";
  EXPECT_LT(rotation_error_deg(r.pose, truth), 0.2);
  EXPECT_LT((r.translation_mm - truth.t_scanner_mm).norm(), 0.3);
}

TEST(Register, NoisyImagesAtSnr20StayWithinThreeTenthsOfADegree) {
  const RigidPose truth = make_pose(25, {-0.3, 0.8, 0.5}, {1.5, 2.0, -1.0});
  Pair p = make_pair(truth, kHalfRes);
  std::mt19937 rng(11);
  std::normal_distribution<float> noise(0.0f, 1.0f / 20.0f);  // body value 1 → SNR 20
  for (auto* img : {&p.fixed, &p.moving})
    for (auto& v : img->data) v += noise(rng);
  const auto r = pmc::recon::register_images(p.fixed, p.moving);
  std::cout << "  SNR 20 rotation error " << rotation_error_deg(r.pose, truth) << " deg\n";
  EXPECT_LT(rotation_error_deg(r.pose, truth), 0.3);
}

TEST(Register, RobustPassesDiscountAnObjectPresentOnlyInTheMovingImage) {
  const RigidPose truth = make_pose(15, {0.2, -0.6, 0.77}, {1.0, -1.0, 0.5});
  Pair p = make_pair(truth, kCoarse);
  // A bright outlier the fixed image lacks (e.g. a hand or a coil in the FOV), beside the body.
  for (int k = 0; k < p.moving.n[2]; ++k)
    for (int j = 0; j < p.moving.n[1]; ++j)
      for (int i = 0; i < p.moving.n[0]; ++i)
        if ((p.moving.position_mm(i, j, k) - Eigen::Vector3d(20, 50, 0)).norm() < 10)
          p.moving.at(i, j, k) = 1.5f;
  pmc::recon::RegistrationSettings s;
  const double plain =
      rotation_error_deg(pmc::recon::register_images(p.fixed, p.moving, s).pose, truth);
  s.robust_passes = 2;
  const auto robust = pmc::recon::register_images(p.fixed, p.moving, s);
  std::cout << "  outlier: plain error " << plain << " deg, robust "
            << rotation_error_deg(robust.pose, truth) << " deg\n";
  EXPECT_LT(rotation_error_deg(robust.pose, truth), 0.15);
  EXPECT_LE(rotation_error_deg(robust.pose, truth), plain);
}

// Regular on-grid sampling, no random points: the same inputs give the same pose, bit for bit;
// and the sampling/region variants meet the same accuracy as the defaults.
TEST(Register, IsDeterministicAndItsSamplingVariantsAgree) {
  const RigidPose truth = make_pose(18, {0.4, 0.6, -0.69}, {2.0, -1.5, 1.0});
  const Pair p = make_pair(truth, kCoarse);
  const auto a = pmc::recon::register_images(p.fixed, p.moving),
             b = pmc::recon::register_images(p.fixed, p.moving);
  EXPECT_EQ(a.pose.R_scanner, b.pose.R_scanner);
  EXPECT_EQ(a.pose.t_scanner_mm, b.pose.t_scanner_mm);
  EXPECT_LT(rotation_error_deg(a.pose, truth), 0.1);
  pmc::recon::RegistrationSettings s;
  s.sampling = pmc::recon::RegistrationSampling::kFull;
  s.region = pmc::recon::RegistrationRegion::kWholeImage;
  EXPECT_LT(rotation_error_deg(pmc::recon::register_images(p.fixed, p.moving, s).pose, truth), 0.1);
}

TEST(Register, RejectsBadImagesAndSettingsWithAMessage) {
  const Image3 ok = centred_grid({8, 8, 8}, {1, 1, 1});
  Image3 small = centred_grid({8, 8, 2}, {1, 1, 1});
  small.data.assign(small.size(), 1.0f);
  Image3 lit = ok;
  lit.data.assign(lit.size(), 1.0f);
  try {
    (void)pmc::recon::register_images(lit, small);
    FAIL() << "expected pmc::Error";
  } catch (const pmc::Error& e) {
    EXPECT_NE(std::string(e.what()).find("8x8x2"), std::string::npos) << e.what();
  }
  EXPECT_THROW((void)pmc::recon::register_images(ok, lit), pmc::Error);  // fixed has no signal
  pmc::recon::RegistrationSettings s;
  s.relaxation = 1.0;
  try {
    (void)pmc::recon::register_images(lit, lit, s);
    FAIL() << "expected pmc::Error";
  } catch (const pmc::Error& e) {
    EXPECT_NE(std::string(e.what()).find("relaxation"), std::string::npos) << e.what();
    EXPECT_EQ(e.kind(), pmc::ErrorKind::kBadInput);
  }
  s = {};
  s.first_step_mm = {1.0};  // three levels need three
  try {
    (void)pmc::recon::register_images(lit, lit, s);
    FAIL() << "expected pmc::Error";
  } catch (const pmc::Error& e) {
    EXPECT_NE(std::string(e.what()).find("first_step_mm"), std::string::npos) << e.what();
  }
}

TEST(Register, AxisAngleOfIsWFirstWithNonNegativeW) {
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(-200 * std::numbers::pi / 180, Eigen::Vector3d::UnitY()).toRotationMatrix();
  const auto a = pmc::recon::axis_angle_of(R);  // = +160° about +Y
  EXPECT_NEAR(a.angle_deg, 160.0, 1e-9);
  EXPECT_NEAR(a.axis.y(), 1.0, 1e-12);
  EXPECT_GE(a.quaternion_wxyz[0], 0.0);
  EXPECT_NEAR(a.quaternion_wxyz[0], std::cos(80 * std::numbers::pi / 180), 1e-12);
  EXPECT_NEAR(a.quaternion_wxyz[2], std::sin(80 * std::numbers::pi / 180), 1e-12);
}

}  // namespace
