// Comparison metrics against closed forms: NRMSE of a scaled copy, SSIM of constants (luminance
// term only), SSIM symmetry and its drop with noise, edge strength of a ramp, the Fig 8 display.
#include <gtest/gtest.h>

#include <random>

#include "pmc/core/error.hpp"
#include "pmc/recon/compare.hpp"

namespace {

using pmc::recon::Image3;

Image3 filled(std::array<int, 3> n, float value, Eigen::Vector3d spacing_mm = {1, 1, 1}) {
  Image3 img;
  img.n = n;
  img.spacing_mm = spacing_mm;
  img.data.assign(img.size(), value);
  return img;
}

Image3 ball(std::array<int, 3> n, double radius_vox) {
  Image3 img = filled(n, 0.0f);
  for (int k = 0; k < n[2]; ++k)
    for (int j = 0; j < n[1]; ++j)
      for (int i = 0; i < n[0]; ++i) {
        const double r = std::hypot(i - n[0] / 2.0, j - n[1] / 2.0, k - n[2] / 2.0);
        img.at(i, j, k) =
            r < radius_vox ? static_cast<float>(1.0 + 0.3 * std::cos(0.7 * i) * std::sin(0.5 * j))
                           : 0.0f;
      }
  return img;
}

TEST(Compare, IdenticalImagesAreAPerfectMatch) {
  const Image3 ref = ball({24, 20, 16}, 7);
  const auto m = pmc::recon::compare_images(ref, ref);
  EXPECT_DOUBLE_EQ(m.nrmse, 0.0);
  EXPECT_NEAR(m.ssim, 1.0, 1e-12);
  EXPECT_NEAR(m.edge_strength, m.edge_strength_ref, 1e-12);
  EXPECT_GT(m.mask_voxels, 1000u);
}

TEST(Compare, NrmseOfAScaledCopyIsTheScaleError) {
  const Image3 ref = ball({24, 20, 16}, 7);
  Image3 a = ref;
  for (auto& v : a.data) v *= 1.1f;
  EXPECT_NEAR(pmc::recon::compare_images(a, ref).nrmse, 0.1, 1e-6);
}

TEST(Compare, MaskIsStrictlyAboveTenPercentOfTheMaximum) {
  Image3 ref = filled({4, 4, 4}, 0.0f);
  ref.data[0] = 10.0f;
  ref.data[1] = 1.0f;   // exactly 10 %: outside
  ref.data[2] = 1.01f;  // inside
  const auto mask = pmc::recon::object_mask(ref);
  EXPECT_EQ(mask[0], 1);
  EXPECT_EQ(mask[1], 0);
  EXPECT_EQ(mask[2], 1);
}

TEST(Compare, SsimOfConstantsIsTheLuminanceTerm) {
  // σ = 0 in both, so SSIM = (2·μa·μr + C1)/(μa² + μr² + C1) with C1 = (0.01·L)², L = 1.
  const Image3 ref = filled({10, 9, 8}, 1.0f);
  const Image3 a = filled({10, 9, 8}, 0.5f);
  const double c1 = 1e-4;
  EXPECT_NEAR(pmc::recon::compare_images(a, ref).ssim, (1.0 + c1) / (1.25 + c1), 1e-9);
}

TEST(Compare, SsimFallsAsNoiseGrows) {
  const Image3 ref = ball({24, 20, 16}, 7);
  Image3 a = ref;
  std::mt19937 rng(7);
  std::normal_distribution<float> noise(0.0f, 0.05f);
  for (auto& v : a.data) v += noise(rng);
  Image3 b = a;
  for (auto& v : b.data) v += noise(rng) * 3.0f;
  const auto mask = pmc::recon::object_mask(ref);
  const double s_a = pmc::recon::ssim(a, ref, mask), s_b = pmc::recon::ssim(b, ref, mask);
  EXPECT_LT(s_a, 1.0);
  EXPECT_LT(s_b, s_a);
  EXPECT_GT(s_b, 0.0);
}

TEST(Compare, EdgeStrengthOfARampIsItsSlopePerMm) {
  Image3 ramp = filled({12, 6, 5}, 0.0f, {0.7, 1.0, 4.0});
  for (int k = 0; k < 5; ++k)
    for (int j = 0; j < 6; ++j)
      for (int i = 0; i < 12; ++i)
        ramp.at(i, j, k) = static_cast<float>(10.0 + 2.0 * 0.7 * i + 0.5 * 4.0 * k);
  const std::vector<unsigned char> all(ramp.size(), 1);
  EXPECT_NEAR(pmc::recon::edge_strength(ramp, all), std::hypot(2.0, 0.5), 1e-5);
}

TEST(Compare, DifferenceDisplayScalesToQuarterOfReferenceMaximum) {
  Image3 ref = filled({4, 4, 4}, 4.0f);
  ref.data[5] = 0.0f;  // outside the mask
  Image3 a = ref;
  a.data[0] = 4.5f;  // |d| = 0.5 = 50 % of the 1.0 full scale
  a.data[1] = 9.0f;  // clipped to 1
  a.data[5] = 3.0f;  // outside the mask: 0
  const Image3 d = pmc::recon::difference_display(a, ref);
  EXPECT_FLOAT_EQ(d.data[0], 0.5f);
  EXPECT_FLOAT_EQ(d.data[1], 1.0f);
  EXPECT_FLOAT_EQ(d.data[2], 0.0f);
  EXPECT_FLOAT_EQ(d.data[5], 0.0f);
  EXPECT_FLOAT_EQ(pmc::recon::difference_image(a, ref).data[5], 3.0f);
}

TEST(Compare, RejectsMismatchedGridsAndEmptyReferences) {
  const Image3 ref = filled({4, 4, 4}, 1.0f);
  try {
    (void)pmc::recon::compare_images(filled({4, 4, 5}, 1.0f), ref);
    FAIL() << "expected pmc::Error";
  } catch (const pmc::Error& e) {
    EXPECT_NE(std::string(e.what()).find("4x4x5"), std::string::npos) << e.what();
    EXPECT_EQ(e.kind(), pmc::ErrorKind::kBadInput);
  }
  EXPECT_THROW((void)pmc::recon::compare_images(ref, filled({4, 4, 4}, 0.0f)), pmc::Error);
  EXPECT_THROW((void)pmc::recon::compare_images(filled({4, 4, 4}, 1.0f, {1, 1, 2}), ref),
               pmc::Error);
}

}  // namespace
