// The digital pineapple: anatomy, phyllotaxis, texture, and no rotational symmetry about X.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <numbers>

#include "pmc/phantoms/phantom.hpp"

namespace pp = pmc::phantoms;
using V = Eigen::Vector3d;

namespace {
const pp::Phantom& pineapple() {
  static const pp::Phantom p = pp::make_phantom("pineapple");
  return p;
}
int label(const std::string& name) { return pineapple().label_of(name); }

// Grid whose object-frame positions are those of a scanner-frame grid seen by an object rotated
// by A: x_O = Aᵀ x_S, so direction = Aᵀ and origin = Aᵀ·origin_S.
pp::Grid3 rotated_grid(const pp::Grid3& g, const Eigen::Matrix3d& A) {
  pp::Grid3 r = g;
  r.direction = A.transpose() * g.direction;
  r.origin_mm = A.transpose() * g.origin_mm;
  return r;
}
}  // namespace

TEST(Pineapple, AnatomyAtKnownPoints) {
  const auto& p = pineapple();
  EXPECT_FALSE(p.additive);
  EXPECT_EQ(p.label_at(V(0, 0, 0)), label("core"));
  EXPECT_EQ(p.label_at(V(60, 0, 0)), label("core"));
  EXPECT_EQ(p.label_at(V(0, 30, 0)), label("flesh"));
  EXPECT_EQ(p.label_at(V(0, 0, -30)), label("flesh"));
  EXPECT_EQ(p.label_at(V(0, 0, 60)), 0);
  EXPECT_EQ(p.label_at(V(-80, 0, 0)), 0);
  // The rind is 3–5 mm thick: walk in from the surface along −Y at x = 0 between eyes.
  int rind_mm = 0;
  for (double y = 49.9; y > 40; y -= 0.1) rind_mm += p.label_at(V(0, y, 0)) == label("rind");
  EXPECT_GE(rind_mm * 0.1, 3.0 - 0.15);
  // Body extent 150 × ~100 mm, crown at +X no more than 40 mm beyond the body.
  const auto box = p.bounds_mm();
  EXPECT_NEAR(box.min().x(), -75, 4);
  EXPECT_GT(box.max().x(), 75 + 20);
  EXPECT_LE(box.max().x(), 75 + 40);
  EXPECT_NEAR(box.max().y() - box.min().y(), 100, 12);
  EXPECT_EQ(p.label_at(V(90, 0, 0)) == label("leaf") || p.label_at(V(80, 0, 0)) == label("leaf"),
            true);
}

TEST(Pineapple, FruitletsOnGoldenAngleLattice) {
  const auto& p = pineapple();
  std::vector<V> eyes;
  for (const auto& prim : p.primitives)
    if (prim.tissue == label("cavity")) eyes.push_back(prim.centre_mm);
  ASSERT_GE(eyes.size(), 140u);
  ASSERT_LE(eyes.size(), 160u);
  for (const auto& c : eyes) EXPECT_EQ(p.label_at(c), label("cavity"));
  // Neighbouring eyes on a golden-angle lattice differ in index by Fibonacci numbers: the
  // 8-, 13- and 21-parastichies. Count the index gaps to each eye's 6 nearest neighbours.
  std::map<int, int> gaps;
  for (std::size_t i = 0; i < eyes.size(); ++i) {
    std::vector<std::pair<double, int>> d;
    for (std::size_t j = 0; j < eyes.size(); ++j)
      if (j != i) d.push_back({(eyes[i] - eyes[j]).norm(), std::abs(int(i) - int(j))});
    std::partial_sort(d.begin(), d.begin() + 6, d.end());
    for (int n = 0; n < 6; ++n) ++gaps[d[std::size_t(n)].second];
  }
  int fib = 0, total = 0;
  for (auto [gap, count] : gaps) {
    total += count;
    if (gap == 8 || gap == 13 || gap == 21) fib += count;
  }
  std::printf("nearest-neighbour index gaps:");
  for (auto [gap, count] : gaps) std::printf(" %d:%d", gap, count);
  std::printf("\n");
  EXPECT_GE(double(fib) / total, 0.8);
  EXPECT_GT(gaps[8], 0);
  EXPECT_GT(gaps[13], 0);
  EXPECT_GT(gaps[21], 0);
}

TEST(Pineapple, FleshHasFibreTexture) {
  const auto& p = pineapple();
  const auto pd = pp::tissue_property(p, pp::TissueProperty::kPd);
  double lo = 1e9, hi = -1e9;
  for (int i = 0; i < 360; ++i) {
    const double a = i * std::numbers::pi / 180;
    const double v = p.value_at(V(5, 30 * std::cos(a), 30 * std::sin(a)), pd);
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  EXPECT_GT(hi - lo, 0.05);
  EXPECT_LT(hi - lo, 0.15);
  EXPECT_DOUBLE_EQ(p.value_at(V(5, 30, 0), pd, false), pd[std::size_t(label("flesh"))]);
}

// Not rotationally symmetric about its long axis: a 10° roll changes its image.
TEST(Pineapple, RollAboutLongAxisChangesTheImage) {
  const auto& p = pineapple();
  const auto pd = pp::tissue_property(p, pp::TissueProperty::kPd);
  const pp::Grid3 g = pp::Grid3::centred({160, 80, 80}, V(1.5, 1.5, 1.5), V(15, 0, 0));
  const auto a = pp::rasterize(p, g, pd, 2);
  const Eigen::Matrix3d roll =
      Eigen::AngleAxisd(10 * std::numbers::pi / 180, V::UnitX()).toRotationMatrix();
  const auto b = pp::rasterize(p, rotated_grid(g, roll), pd, 2);
  double num = 0, den = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    num += double(a[i] - b[i]) * double(a[i] - b[i]);
    den += double(a[i]) * double(a[i]);
  }
  const double nrmse = std::sqrt(num / den);
  std::printf("10 deg roll about X: NRMSE %.4f\n", nrmse);
  EXPECT_GE(nrmse, 0.05);
  // Without the texture the anatomy alone (eyes, bracts, crown, flattening) must still break it.
  const auto a0 = pp::rasterize(p, g, pd, 2, false);
  const auto b0 = pp::rasterize(p, rotated_grid(g, roll), pd, 2, false);
  num = den = 0;
  for (std::size_t i = 0; i < a0.size(); ++i) {
    num += double(a0[i] - b0[i]) * double(a0[i] - b0[i]);
    den += double(a0[i]) * double(a0[i]);
  }
  std::printf("10 deg roll about X, texture off: NRMSE %.4f\n", std::sqrt(num / den));
  EXPECT_GE(std::sqrt(num / den), 0.05);
}

TEST(Pineapple, RotatedGridMatchesPointwiseLabels) {
  const auto& p = pineapple();
  const Eigen::Matrix3d A = Eigen::AngleAxisd(0.4, V(1, 2, -1).normalized()).toRotationMatrix();
  const pp::Grid3 g = rotated_grid(pp::Grid3::centred({40, 30, 30}, V(4, 4, 4)), A);
  const auto labels = pp::rasterize_labels(p, g);
  int mismatches = 0;
  for (int k = 0; k < g.n[2]; ++k)
    for (int j = 0; j < g.n[1]; ++j)
      for (int i = 0; i < g.n[0]; ++i)
        mismatches += labels[g.index(i, j, k)] != p.label_at(g.position_mm(i, j, k));
  EXPECT_EQ(mismatches, 0);
}

// The block planner (bounding boxes, inside/outside pruning, uniform blocks) must not change a
// single sub-sample: compare with the brute-force average of value_at on a fine grid at the rind.
TEST(Pineapple, RasterEqualsBruteForceSupersampling) {
  const auto& p = pineapple();
  const auto pd = pp::tissue_property(p, pp::TissueProperty::kPd);
  for (const V& centre : {V(10, 40, 10), V(85, 0, 0)}) {
    const pp::Grid3 g = pp::Grid3::centred({24, 24, 24}, V(0.8, 0.9, 1.0), centre);
    const auto img = pp::rasterize(p, g, pd, 2);
    double max_err = 0;
    for (int k = 0; k < g.n[2]; ++k)
      for (int j = 0; j < g.n[1]; ++j)
        for (int i = 0; i < g.n[0]; ++i) {
          double acc = 0;
          for (int s = 0; s < 8; ++s)
            acc +=
                p.value_at(g.position_mm(i + ((s & 1) ? 0.25 : -0.25), j + ((s & 2) ? 0.25 : -0.25),
                                         k + ((s & 4) ? 0.25 : -0.25)),
                           pd);
          max_err = std::max(max_err, std::abs(acc / 8 - double(img[g.index(i, j, k)])));
        }
    EXPECT_LT(max_err, 1e-6) << centre.transpose();
  }
}

TEST(Pineapple, TissueTable) {
  const auto& t = pineapple().tissues;
  auto at = [&](const std::string& n) { return t[std::size_t(label(n))]; };
  EXPECT_EQ(at("flesh").t1_ms, 800);
  EXPECT_EQ(at("flesh").t2star_ms, 30);
  EXPECT_EQ(at("core").t1_ms, 900);
  EXPECT_EQ(at("core").t2star_ms, 25);
  EXPECT_EQ(at("rind").t1_ms, 400);
  EXPECT_EQ(at("rind").t2star_ms, 8);
  EXPECT_EQ(at("cavity").chi_ppm, 0.36);
  EXPECT_EQ(at("flesh").chi_ppm, -9.05);
  EXPECT_EQ(at("cavity").pd, 0);
  for (const auto& n : {"bract", "leaf"}) EXPECT_GE(label(n), 1);
}
