// Gradient nonlinearity seen in the image: an off-centre sphere appears displaced by the field, and
// the CLI takes `--effects all,gradnl`.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>

#include "pmc/phantoms/phantom.hpp"
#include "pmc/seqsim/engine.hpp"
#include "test_util.hpp"

using namespace pmc;
using namespace pmc::seqsim;

namespace {

constexpr double kCentreXmm = 60, kRadiusMm = 20;

phantoms::Phantom small_sphere() {
  phantoms::Phantom ph = phantoms::make_phantom("sphere");
  ph.primitives[0].centre_mm = Eigen::Vector3d(kCentreXmm, 0, 0);
  ph.primitives[0].semi_axes_mm = Eigen::Vector3d::Constant(kRadiusMm);
  return ph;
}

// Magnitude-weighted centroid of the reconstructed image within 35 mm of the sphere's centre,
// scanner frame (voxel N/2 at the isocentre). The mask keeps the ringing tails, which wrap around
// the FOV and do not move with the object, out of the sum.
Eigen::Vector3d centroid_mm(const Protocol& p, const std::vector<float>& img) {
  const auto& n = p.matrix;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  double w = 0;
  for (int k = 0; k < n[2]; ++k)
    for (int j = 0; j < n[1]; ++j)
      for (int i = 0; i < n[0]; ++i) {
        const double v = img[size_t(i) + size_t(n[0]) * (size_t(j) + size_t(n[1]) * size_t(k))];
        const Eigen::Vector3d x((i - n[0] / 2) * p.voxel_mm[0], (j - n[1] / 2) * p.voxel_mm[1],
                                (k - n[2] / 2) * p.voxel_mm[2]);
        if ((x - Eigen::Vector3d(kCentreXmm, 0, 0)).norm() > kRadiusMm + 15) continue;
        sum += v * x;
        w += v;
      }
  return sum / w;
}

// The pushforward's centroid moves by the mean of D over the (uniform) sphere: D(centre) plus the
// cubic's second-order term (≈ 9 % more at 60 mm for a 20 mm radius).
Eigen::Vector3d mean_displacement_mm(const phantoms::ScannerGeometry& s) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  int count = 0;
  const double step = 0.5;
  for (double z = -kRadiusMm; z <= kRadiusMm; z += step)
    for (double y = -kRadiusMm; y <= kRadiusMm; y += step)
      for (double x = -kRadiusMm; x <= kRadiusMm; x += step) {
        if (x * x + y * y + z * z > kRadiusMm * kRadiusMm) continue;
        sum += s.gradnl_displacement_mm(Eigen::Vector3d(kCentreXmm + x, y, z));
        ++count;
      }
  return sum / count;
}

}  // namespace

TEST(GradnlImage, OffCentreSphereAppearsDisplacedByTheField) {
  Protocol p = preset_protocol("quick");
  p.matrix = {96, 64, 32};
  p.voxel_mm = {2.5, 2.5, 4};  // FOV 240 × 160 × 128: the sphere stays clear of the read FOV's edge
  p.validate("test");
  const ScanPlan plan = plan_fixed(p, {}, Eigen::Matrix3d::Identity());
  auto scanner = phantoms::ScannerGeometry::defaults(8);
  scanner.gradnl_strength = 5.0;
  const phantoms::Phantom ph = small_sphere();
  EngineOptions o;
  o.physics.effects = Effects::parse("gradnl");
  const Eigen::Vector3d on =
      centroid_mm(p, seqsim_test::sos_image(plan, simulate(plan, ph, scanner, o)));
  o.physics.effects.gradnl = false;
  const Eigen::Vector3d off =
      centroid_mm(p, seqsim_test::sos_image(plan, simulate(plan, ph, scanner, o)));
  const Eigen::Vector3d shift = on - off, expected = mean_displacement_mm(scanner);
  // Control: the same sphere moved rigidly by the expected shift, no gradnl, measured the same way
  // (the masked magnitude centroid reads a rigid shift ~3 % short: ringing cut by the mask).
  phantoms::Phantom moved = ph;
  moved.primitives[0].centre_mm += expected;
  const Eigen::Vector3d rigid =
      centroid_mm(p, seqsim_test::sos_image(plan, simulate(plan, moved, scanner, o))) - off;
  const Eigen::Vector3d at_centre =
      scanner.gradnl_displacement_mm(Eigen::Vector3d(kCentreXmm, 0, 0));
  std::printf(
      "gradnl image: sphere r=%.0f mm at x=%.0f mm, 5 mm at 100 mm: centroid shift (%.3f, %.3f, "
      "%.3f) mm, "
      "expected mean D (%.3f, %.3f, %.3f), D(centre) %.3f, sphere moved rigidly by the mean D "
      "reads %.3f; "
      "gradnl off centroid x %.3f mm\n",
      kRadiusMm, kCentreXmm, shift.x(), shift.y(), shift.z(), expected.x(), expected.y(),
      expected.z(), at_centre.x(), rigid.x(), off.x());
  // 0.03 mm = 1.2 % of a voxel: tight enough to tell the mean of D from D(centre) (0.1 mm apart).
  EXPECT_NEAR(shift.x(), rigid.x(), 0.03);
  EXPECT_GT(shift.x(), 0.9 * expected.x());
  EXPECT_NEAR(shift.y(), 0.0, 0.03);
  EXPECT_NEAR(shift.z(), 0.0, 0.03);
  EXPECT_NEAR(off.x(), kCentreXmm, 0.1);
}

TEST(GradnlImage, CliTakesAllPlusGradnl) {
  const std::string out = seqsim_test::scratch("gradnl-cli.h5");
  std::filesystem::remove(out);
  std::string err;
  ASSERT_EQ(
      seqsim_test::run_pmcsim(
          "scan --protocol quick --phantom sphere --coils 2 --effects all,gradnl -o " + out, &err),
      0)
      << err;
  EXPECT_TRUE(std::filesystem::exists(out));
  EXPECT_NE(err.find("effects coils,b0,b1,slab,noise,t2star,gradnl,spinhistory"), std::string::npos)
      << err;
  EXPECT_NE(err.find("gradnl warp"), std::string::npos) << err;  // the engine's stage line
  EXPECT_EQ(seqsim_test::run_pmcsim("scan --effects all,bogus -o " + out, &err), 2);
}
