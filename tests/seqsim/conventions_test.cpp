// Frames pinned by images: rotate by A about the isocentre and scan with G = A → the stationary
// image; with G = I → the image of the analytically rotated phantom; with G = Aᵀ → neither.
#include <gtest/gtest.h>

#include "pmc/phantoms/phantom.hpp"
#include "pmc/seqsim/engine.hpp"
#include "test_util.hpp"

using namespace pmc;
using namespace pmc::seqsim;

namespace {

Protocol conv_protocol() {
  Protocol p = preset_protocol("quick");
  p.matrix = {48, 40, 20};
  p.voxel_mm = {4, 4, 6.4};  // FOV 192 × 160 × 128
  p.validate("test");
  return p;
}

EngineOptions no_effects() {
  EngineOptions o;
  o.physics.effects = Effects::none();
  o.accuracy.supersample = 4;
  o.accuracy.max_spacing_mm =
      0.8;  // the raster's edge error scales with h: 5.5e-3 at 2 mm, 7.8e-4 at 1 mm
  // These tests check the frames of the object-frame simulation: a static rotated pose must not be
  // baked into the phantom (which would make G = I against the rotated phantom's scan trivial).
  o.accuracy.bake_static_pose = false;
  return o;
}

std::vector<float> image(const ScanPlan& plan, const phantoms::Phantom& ph) {
  return seqsim_test::sos_image(
      plan, simulate(plan, ph, phantoms::ScannerGeometry::defaults(1), no_effects()));
}

phantoms::Phantom rotated(const phantoms::Phantom& p, const Eigen::Matrix3d& A) {
  phantoms::Phantom q = p;
  for (auto& prim : q.primitives) {
    prim.centre_mm = A * prim.centre_mm;
    prim.R_object_from_local = A * prim.R_object_from_local;
  }
  return q;
}

struct Fixture {
  Protocol p = conv_protocol();
  phantoms::Phantom ph = phantoms::make_phantom("ellipsoids");
  Eigen::Quaterniond q{Eigen::AngleAxisd(20 * M_PI / 180, Eigen::Vector3d(1, 2, -1).normalized())};
  Eigen::Matrix3d A = q.toRotationMatrix();
  phantoms::Pose pose() const { return {q, Eigen::Vector3d::Zero()}; }
};

}  // namespace

TEST(Conventions, RotateAndCorrectGivesStationaryImage) {
  Fixture f;
  const auto stationary = image(plan_fixed(f.p, {}, Eigen::Matrix3d::Identity()), f.ph);
  const auto corrected = image(plan_fixed(f.p, f.pose(), f.A), f.ph);
  const double e = seqsim_test::nrmse(corrected, stationary);
  std::printf("G = A vs stationary: NRMSE %.2e\n", e);
  EXPECT_LE(e, 1e-3);
  const auto wrong = image(plan_fixed(f.p, f.pose(), f.A.transpose()), f.ph);
  const double e_wrong = seqsim_test::nrmse(wrong, stationary);
  std::printf("G = A^T vs stationary: NRMSE %.3f\n", e_wrong);
  EXPECT_GE(e_wrong, 0.05);
}

TEST(Conventions, UncorrectedGivesTheRotatedPhantomsImage) {
  Fixture f;
  const auto of_rotated =
      image(plan_fixed(f.p, {}, Eigen::Matrix3d::Identity()), rotated(f.ph, f.A));
  const auto uncorrected = image(plan_fixed(f.p, f.pose(), Eigen::Matrix3d::Identity()), f.ph);
  const double e = seqsim_test::nrmse(uncorrected, of_rotated);
  std::printf("G = I vs scan of the rotated phantom: NRMSE %.2e\n", e);
  EXPECT_LE(e, 1e-3);
  const auto wrong = image(plan_fixed(f.p, f.pose(), f.A.transpose()), f.ph);
  const double e_wrong = seqsim_test::nrmse(wrong, of_rotated);
  std::printf("G = A^T vs rotated phantom: NRMSE %.3f\n", e_wrong);
  EXPECT_GE(e_wrong, 0.05);
}

TEST(Conventions, TenDegreeStepMidScanUncorrectedCorrupts) {
  Fixture f;
  const auto stationary = image(plan_fixed(f.p, {}, Eigen::Matrix3d::Identity()), f.ph);
  ScanPlan step = plan_fixed(f.p, {}, Eigen::Matrix3d::Identity());
  const Eigen::Quaterniond q10(Eigen::AngleAxisd(10 * M_PI / 180, Eigen::Vector3d::UnitX()));
  for (size_t i = step.lines.size() / 2; i < step.lines.size(); ++i)
    step.lines[i].pose.q_scanner_from_object = q10;
  const double e = seqsim_test::nrmse(image(step, f.ph), stationary);
  std::printf("10 deg roll mid-scan, uncorrected: NRMSE %.3f vs stationary\n", e);
  EXPECT_GE(e, 0.05);
  // Corrected with the truth, the same step leaves (almost) the stationary image.
  for (size_t i = step.lines.size() / 2; i < step.lines.size(); ++i)
    step.lines[i].G = q10.toRotationMatrix();
  EXPECT_LE(seqsim_test::nrmse(image(step, f.ph), stationary), 1e-3);
}
