// FFT reconstruction: centred-index placement of known objects, scaling, coil combination.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdlib>
#include <filesystem>

#include "pmc/core/error.hpp"
#include "pmc/recon/reconstruct.hpp"
#include "recon_test_util.hpp"
#include "synthetic_raw.hpp"

using pmc::recon::KSpace;
using pmc::test::point_kspace;
using pmc::test::PointObject;

namespace {
const Eigen::Vector3d kFov(16.0, 24.0, 32.0);  // 16x12x8 voxels of 1 x 2 x 4 mm
constexpr int kNx = 16, kNy = 12, kNz = 8;
constexpr double kVoxelMm3 = 1.0 * 2.0 * 4.0;

// Largest |value| over the image other than at voxel (i, j, k).
float max_elsewhere(const pmc::recon::ComplexImage3& im, int i0, int j0, int k0) {
  float m = 0;
  for (int k = 0; k < im.n[2]; ++k)
    for (int j = 0; j < im.n[1]; ++j)
      for (int i = 0; i < im.n[0]; ++i)
        if (i != i0 || j != j0 || k != k0) m = std::max(m, std::abs(im.at(i, j, k)));
  return m;
}
}  // namespace

TEST(Reconstruct, DeltaLandsAtCentredVoxelWithExactValue) {
  // A point at x0 = (a Δx, b Δy, c Δz) must land at voxel (N/2 + a, ...) with value amplitude/ΔV
  // and zero phase: this pins the sign of the exponent, the centring and the global phase.
  const int offsets[][3] = {{0, 0, 0}, {3, -2, 1}, {-8, 5, -4}, {7, -6, 3}};
  for (const auto& o : offsets) {
    const Eigen::Vector3d x0(o[0] * 1.0, o[1] * 2.0, o[2] * 4.0);
    const std::complex<double> amp(2.0, 0.0);
    const KSpace ks = point_kspace(kNx, kNy, kNz, kFov, {{x0, amp}}, {{1.0, 0.0}});
    const auto coils = pmc::recon::reconstruct_coils(ks);
    ASSERT_EQ(coils.size(), 1u);
    const int i = kNx / 2 + o[0], j = kNy / 2 + o[1], k = kNz / 2 + o[2];
    const std::complex<float> v = coils[0].at(i, j, k);
    EXPECT_NEAR(v.real(), 2.0 / kVoxelMm3, 1e-5) << o[0] << "," << o[1] << "," << o[2];
    EXPECT_NEAR(v.imag(), 0.0, 1e-5);
    EXPECT_LT(max_elsewhere(coils[0], i, j, k), 1e-5);
    // And the voxel's world position is x0 (reference orientation, FOV centred at the isocentre).
    const Eigen::Vector3d w = pmc::recon::recon_geometry(ks).position_mm(i, j, k);
    EXPECT_LT((w - x0).norm(), 1e-9);
  }
}

TEST(Reconstruct, OddMatrixUsesTheSameCentring) {
  const Eigen::Vector3d fov(16.0, 15.0, 7.0);  // ny = 5 (3 mm), nz = 7 (1 mm): odd sizes
  const Eigen::Vector3d x0(-3.0, 6.0, -2.0);
  const KSpace ks = point_kspace(kNx, 5, 7, fov, {{x0, {1.0, 0.0}}}, {{1.0, 0.0}});
  const auto coils = pmc::recon::reconstruct_coils(ks);
  const std::complex<float> v = coils[0].at(kNx / 2 - 3, 5 / 2 + 2, 7 / 2 - 2);
  EXPECT_NEAR(v.real(), 1.0 / 3.0, 1e-5);
  EXPECT_NEAR(v.imag(), 0.0, 1e-5);
}

TEST(Reconstruct, OversamplingRemovedWithoutAliasingAcrossReadout) {
  // A point outside the reconstructed FOVx but inside the 2x oversampled readout FOV must not
  // fold into the cropped image.
  const Eigen::Vector3d outside(11.0, 0.0, 0.0);  // FOVx/2 = 8 mm < 11 mm < 16 mm
  const KSpace ks = point_kspace(kNx, kNy, kNz, kFov, {{outside, {1.0, 0.0}}}, {{1.0, 0.0}});
  const pmc::recon::Image3 img = pmc::recon::reconstruct_sos(ks);
  EXPECT_EQ(img.n, (std::array<int, 3>{kNx, kNy, kNz}));
  float m = 0;
  for (float v : img.data) m = std::max(m, v);
  EXPECT_LT(m, 1e-5);
}

TEST(Reconstruct, SumOfSquaresCombinesCoils) {
  const std::vector<std::complex<double>> sens = {{0.6, 0.8}, {-0.3, 0.1}, {0.0, -2.0}};
  double rss = 0;
  for (const auto& s : sens) rss += std::norm(s);
  rss = std::sqrt(rss);
  const Eigen::Vector3d a(2.0, 4.0, -8.0), b(-5.0, -10.0, 12.0);
  const KSpace ks = point_kspace(kNx, kNy, kNz, kFov, {{a, {1.0, 0.0}}, {b, {0.0, 3.0}}}, sens);
  const pmc::recon::Image3 img = pmc::recon::reconstruct_sos(ks);
  EXPECT_NEAR(img.at(kNx / 2 + 2, kNy / 2 + 2, kNz / 2 - 2), rss * 1.0 / kVoxelMm3, 1e-5);
  EXPECT_NEAR(img.at(kNx / 2 - 5, kNy / 2 - 5, kNz / 2 + 3), rss * 3.0 / kVoxelMm3, 1e-5);
  const auto coils = pmc::recon::reconstruct_coils(ks);
  for (std::size_t c = 0; c < sens.size(); ++c) {
    const std::complex<float> v = coils[c].at(kNx / 2 + 2, kNy / 2 + 2, kNz / 2 - 2);
    EXPECT_NEAR(std::abs(std::complex<double>(v) - sens[c] / kVoxelMm3), 0.0, 1e-5) << "coil " << c;
  }
}

TEST(Reconstruct, ObliqueReferenceGeometryMapsLogicalToScanner) {
  const Eigen::Matrix3d dirs =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.3, -1, 0.5).normalized()).toRotationMatrix();
  const Eigen::Vector3d centre(10.0, -20.0, 5.0);
  const Eigen::Vector3d x_logical(3.0, -4.0, 8.0);
  const KSpace ks =
      point_kspace(kNx, kNy, kNz, kFov, {{x_logical, {1.0, 0.0}}}, {{1.0, 0.0}}, dirs, centre);
  const pmc::recon::Image3 img = pmc::recon::reconstruct_sos(ks);
  const int i = kNx / 2 + 3, j = kNy / 2 - 2, k = kNz / 2 + 2;
  EXPECT_NEAR(img.at(i, j, k), 1.0 / kVoxelMm3, 1e-5);
  EXPECT_LT((img.position_mm(i, j, k) - (centre + dirs * x_logical)).norm(), 1e-9);
  EXPECT_LT((img.direction - dirs).norm(), 1e-12);
}

TEST(Reconstruct, RepeatedCallsReuseThePlanAndAgree) {
  const KSpace ks =
      point_kspace(kNx, kNy, kNz, kFov, {{{1.0, 2.0, 4.0}, {1.0, 0.0}}}, {{1.0, 0.0}});
  const auto a = pmc::recon::reconstruct_sos(ks);
  const auto b = pmc::recon::reconstruct_sos(ks);
  EXPECT_EQ(a.data, b.data);
}

TEST(Reconstruct, CoverageCountsMissingAndDuplicateLines) {
  KSpace ks = point_kspace(kNx, kNy, kNz, kFov, {}, {{1.0, 0.0}});
  EXPECT_EQ(pmc::recon::coverage(ks).missing, 0u);
  ks.lines[5].step1 = ks.lines[4].step1;
  ks.lines[5].step2 = ks.lines[4].step2;
  const auto c = pmc::recon::coverage(ks);
  EXPECT_EQ(c.missing, 1u);
  EXPECT_EQ(c.duplicates, 1u);
}

TEST(Reconstruct, RejectsInconsistentKSpace) {
  KSpace ks = point_kspace(kNx, kNy, kNz, kFov, {}, {{1.0, 0.0}});
  ks.lines[3].step1 = kNy;
  EXPECT_THROW(pmc::recon::reconstruct_sos(ks), pmc::Error);
  ks.lines[3].step1 = 0;
  ks.data.pop_back();
  EXPECT_THROW(pmc::recon::reconstruct_sos(ks), pmc::Error);
}

TEST(Reconstruct, MeasuredPlanSavesWisdomAndGivesTheSameImage) {
  pmc::test::TempDir dir;
  ::setenv("XDG_CACHE_HOME", dir.file("cache").c_str(), 1);
  const KSpace ks =
      point_kspace(10, 6, 4, {10.0, 6.0, 4.0}, {{{2.0, -1.0, 1.0}, {1.0, 0.0}}}, {{1.0, 0.0}});
  const auto estimated = pmc::recon::reconstruct_sos(ks);
  pmc::recon::measure_fft_plan(ks);
  EXPECT_TRUE(std::filesystem::exists(dir.file("cache/pmcsim/fftw3f-wisdom")));
  const auto measured = pmc::recon::reconstruct_sos(ks);
  ::unsetenv("XDG_CACHE_HOME");
  ASSERT_EQ(measured.data.size(), estimated.data.size());
  for (std::size_t v = 0; v < measured.data.size(); ++v)
    EXPECT_NEAR(measured.data[v], estimated.data[v], 1e-5);
  EXPECT_NEAR(measured.at(5 + 2, 3 - 1, 2 + 1), 1.0, 1e-5);
}

TEST(Reconstruct, MissingLinesAreZeroEvenAfterAFullScanOnTheSameGrid) {
  // The grid buffer is reused between calls: a later scan with lines missing must not see the
  // previous scan's samples there.
  const KSpace full =
      point_kspace(kNx, kNy, kNz, kFov, {{{1.0, 2.0, 4.0}, {1.0, 0.0}}}, {{1.0, 0.0}});
  pmc::recon::reconstruct_sos(full);
  KSpace only_centre = full;
  only_centre.lines.clear();
  only_centre.data.clear();
  for (std::size_t l = 0; l < full.lines.size(); ++l)
    if (full.lines[l].step1 == kNy / 2 && full.lines[l].step2 == kNz / 2) {
      only_centre.lines.push_back(full.lines[l]);
      only_centre.data.insert(only_centre.data.end(), full.line_data(l, 0),
                              full.line_data(l, 0) + full.nro);
    }
  ASSERT_EQ(only_centre.lines.size(), 1u);
  // One central line: the image is the point smeared uniformly along phase and partition.
  const pmc::recon::Image3 img = pmc::recon::reconstruct_sos(only_centre);
  const float expected = float(1.0 / (kVoxelMm3 * kNy * kNz));
  for (int k = 0; k < kNz; ++k)
    for (int j = 0; j < kNy; ++j)
      EXPECT_NEAR(img.at(kNx / 2 + 1, j, k), expected, 1e-6) << j << "," << k;
}
