// Rasterisation against the analytic transform, labels, properties, determinism.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>

#include "pmc/core/error.hpp"
#include "pmc/phantoms/phantom.hpp"

namespace pp = pmc::phantoms;
using V = Eigen::Vector3d;
using cd = std::complex<double>;

namespace {
constexpr double kPi = std::numbers::pi;

// DTFT of a raster at k (separable exponentials), divided by the voxel box filter ∏ sinc(π k_i h_i)
// (numpy convention sinc(x)=sin(πx)/(πx): the FT of a box of width h is h·sin(πkh)/(πkh)).
cd dtft_deboxed(const std::vector<float>& img, const pp::Grid3& g, const V& k) {
  std::vector<cd> ex[3];
  for (int a = 0; a < 3; ++a) {
    ex[a].resize(std::size_t(g.n[std::size_t(a)]));
    for (int i = 0; i < g.n[std::size_t(a)]; ++i)
      ex[a][std::size_t(i)] =
          std::polar(1.0, -2 * kPi * k[a] * (g.origin_mm[a] + i * g.spacing_mm[a]));
  }
  cd sum = 0;
  for (int kk = 0; kk < g.n[2]; ++kk)
    for (int j = 0; j < g.n[1]; ++j) {
      cd row = 0;
      for (int i = 0; i < g.n[0]; ++i) {
        const float v = img[g.index(i, j, kk)];
        if (v != 0.0f) row += double(v) * ex[0][std::size_t(i)];
      }
      sum += row * ex[1][std::size_t(j)] * ex[2][std::size_t(kk)];
    }
  double box = 1;
  for (int a = 0; a < 3; ++a) {
    const double u = kPi * k[a] * g.spacing_mm[a];
    box *= u == 0 ? 1.0 : std::sin(u) / u;
  }
  return sum * g.spacing_mm.prod() / box;
}

std::vector<V> k_set(const pp::Grid3& g, int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::vector<V> ks{V::Zero()};
  for (int i = 1; i < n; ++i) {
    V k;
    for (int a = 0; a < 3; ++a) {
      const double kmax = 0.25 / g.spacing_mm[a];  // half the grid's Nyquist frequency
      k[a] = std::uniform_real_distribution<double>(-kmax, kmax)(rng);
    }
    ks.push_back(k);
  }
  return ks;
}

// What the DTFT of the exactly voxel-averaged object is (Poisson summation): the analytic FT plus
// its aliases F(k + m/h)·box(k + m/h)·exp(i2π m·o/h), de-boxed like the raster's. With
// max_alias = 0 this is the plain analytic FT.
cd reference(const pp::Phantom& ph, const std::vector<double>& values, const pp::Grid3& g,
             const V& k, int max_alias) {
  auto box = [&](const V& q) {
    double b = 1;
    for (int a = 0; a < 3; ++a) {
      const double u = kPi * q[a] * g.spacing_mm[a];
      b *= u == 0 ? 1.0 : std::sin(u) / u;
    }
    return b;
  };
  cd sum = 0;
  for (int mz = -max_alias; mz <= max_alias; ++mz)
    for (int my = -max_alias; my <= max_alias; ++my)
      for (int mx = -max_alias; mx <= max_alias; ++mx) {
        const V m(mx, my, mz);
        const V q = k + m.cwiseQuotient(g.spacing_mm);
        const double phase = 2 * kPi * m.cwiseQuotient(g.spacing_mm).dot(g.origin_mm);
        sum += ph.fourier(q, values) * box(q) * std::polar(1.0, phase);
      }
  return sum / box(k);
}

double normwise_error(const pp::Phantom& ph, const pp::Grid3& g, int ss, const std::vector<V>& ks,
                      int max_alias) {
  const std::vector<double> values = pp::tissue_property(ph, pp::TissueProperty::kPd);
  const auto img = pp::rasterize(ph, g, values, ss);
  double num = 0, den = 0;
  for (const V& k : ks) {
    const cd ref = reference(ph, values, g, k, max_alias);
    num += std::norm(dtft_deboxed(img, g, k) - ref);
    den += std::norm(ref);
  }
  return std::sqrt(num / den);
}

pp::Phantom one_ellipsoid() {
  pp::Phantom ph = pp::make_phantom("ellipsoids");
  ph.primitives.resize(
      1);  // centre (20,-10,5) mm, semi-axes (35,22,18) mm, rotated 30° about (1,1,0)
  return ph;
}
}  // namespace

// The acceptance figure: ≤ 1e-3 at 4× supersampling; the curve is printed for docs/phantoms.md.
TEST(Rasterize, SupersampledDtftMatchesAnalyticTransform) {
  const pp::Phantom ph = one_ellipsoid();
  const pp::Grid3 g = pp::Grid3::centred({96, 96, 96}, V(1.0, 1.0, 1.0), V(20, -10, 5));
  const auto ks = k_set(g, 300, 7);
  double err[4], alias_corrected[4];
  const int ss[4] = {1, 2, 4, 8};
  for (int i = 0; i < 4; ++i) {
    err[i] = normwise_error(ph, g, ss[i], ks, 0);
    alias_corrected[i] = normwise_error(ph, g, ss[i], ks, 3);
    std::printf(
        "supersample %d: normwise DTFT error %.3e (aliases of the grid included in the reference: "
        "%.3e)\n",
        ss[i], err[i], alias_corrected[i]);
  }
  EXPECT_LE(err[2], 1e-3);              // against the plain analytic FT, as the acceptance asks
  EXPECT_LE(alias_corrected[2], 1e-3);  // the rasteriser's own partial-volume error
  for (int i = 1; i < 4; ++i) EXPECT_LT(alias_corrected[i], 0.5 * alias_corrected[i - 1]) << ss[i];
}

TEST(Rasterize, AdditiveSumsOverlaps) {
  const pp::Phantom ph = pp::make_phantom("shepp-logan");
  const auto values = pp::tissue_property(ph, pp::TissueProperty::kPd);
  // Inside the outer shell only (2.0) and inside the brain (2.0 − 0.8).
  EXPECT_NEAR(ph.value_at(V(0, 0.9 * 90, 0) - V(0, 0.5, 0), values), 2.0, 1e-12);
  EXPECT_NEAR(ph.value_at(V(0, 0, 0.6 * 90), values), 1.2, 1e-12);
  const pp::Grid3 g = pp::Grid3::centred({45, 45, 45}, V(4, 4, 4));
  const auto img = pp::rasterize(ph, g, values, 1);
  const auto centre = g.index(22, 22, 22);
  EXPECT_NEAR(double(img[centre]), ph.value_at(g.position_mm(22, 22, 22), values), 1e-6);
}

TEST(Rasterize, MatchesPointwiseValueAtSupersampleOne) {
  for (const auto& name : pp::phantom_names()) {
    const pp::Phantom ph = pp::make_phantom(name);
    const auto values = pp::tissue_property(ph, pp::TissueProperty::kPd);
    const pp::Grid3 g = pp::Grid3::centred({37, 29, 23}, V(5.3, 6.1, 7.7), V(1, 2, 3));
    const auto img = pp::rasterize(ph, g, values, 1);
    const auto labels = pp::rasterize_labels(ph, g);
    int mismatches = 0;
    for (int k = 0; k < g.n[2]; ++k)
      for (int j = 0; j < g.n[1]; ++j)
        for (int i = 0; i < g.n[0]; ++i) {
          const V x = g.position_mm(i, j, k);
          mismatches += std::abs(double(img[g.index(i, j, k)]) - ph.value_at(x, values)) > 1e-5;
          mismatches += labels[g.index(i, j, k)] != ph.label_at(x);
        }
    EXPECT_EQ(mismatches, 0) << name;
  }
}

TEST(Rasterize, PartialVolumeMeanIsTheVolume) {
  const pp::Phantom ph = pp::make_phantom("sphere");
  const pp::Grid3 g = pp::Grid3::centred({32, 32, 32}, V(4, 4, 4));
  const auto img = pp::rasterize(ph, g, {0.0, 1.0}, 4);
  double sum = 0;
  for (float v : img) sum += double(v);
  const double vol = 4.0 / 3.0 * kPi * 50 * 50 * 50;
  EXPECT_NEAR(sum * 64, vol, 2e-3 * vol);
}

TEST(Rasterize, PropertyMapsUseLabels) {
  const pp::Phantom ph = pp::make_phantom("shepp-logan");
  const pp::Grid3 g = pp::Grid3::centred({20, 20, 20}, V(10, 10, 10));
  const auto t1 = pp::rasterize_property(ph, g, pp::TissueProperty::kT1, 1);
  const auto labels = pp::rasterize_labels(ph, g);
  for (std::size_t i = 0; i < g.size(); ++i)
    ASSERT_NEAR(double(t1[i]), ph.tissues[std::size_t(labels[i])].t1_ms, 1e-3);
}

TEST(Rasterize, BadInputThrows) {
  const pp::Phantom ph = pp::make_phantom("sphere");
  pp::Grid3 g = pp::Grid3::centred({4, 4, 0}, V(1, 1, 1));
  EXPECT_THROW(pp::rasterize(ph, g, {0.0, 1.0}), pmc::Error);
  g.n = {4, 4, 4};
  EXPECT_THROW(pp::rasterize(ph, g, {0.0}), pmc::Error);
  EXPECT_THROW(pp::rasterize(ph, g, {0.0, 1.0}, 0), pmc::Error);
  EXPECT_THROW(pp::make_phantom("banana"), pmc::Error);
}

TEST(Rasterize, DeterministicAcrossRuns) {
  const pp::Phantom ph = pp::make_phantom("pineapple");
  const pp::Grid3 g = pp::Grid3::centred({70, 50, 50}, V(2.5, 2.5, 2.5), V(15, 0, 0));
  const auto pd = pp::tissue_property(ph, pp::TissueProperty::kPd);
  EXPECT_EQ(pp::rasterize(ph, g, pd, 2), pp::rasterize(ph, g, pd, 2));
}

// Moving the phantom analytically equals sampling the original at the inverse-mapped points, and
// the moved phantom's FT is the shift/rotation theorem applied to the original's.
TEST(Transformed, MatchesInverseMappedSamplingAndFourier) {
  const Eigen::Matrix3d A = Eigen::AngleAxisd(0.6, V(1, -2, 0.5).normalized()).toRotationMatrix();
  const V t(4, -7, 9);
  for (const auto& name : {"pineapple", "shepp-logan"}) {
    const pp::Phantom ph = pp::make_phantom(name);
    const pp::Phantom moved = pp::transformed(ph, A, t);
    const auto pd = pp::tissue_property(ph, pp::TissueProperty::kPd);
    for (const V& x : {V(10, 20, -5), V(-40, 3, 30), V(70, -10, 2), V(0, 0, 0)})
      EXPECT_NEAR(moved.value_at(A * x + t, pd), ph.value_at(x, pd), 1e-9) << name;
  }
  const pp::Phantom sl = pp::make_phantom("shepp-logan");
  const auto pd = pp::tissue_property(sl, pp::TissueProperty::kPd);
  const pp::Phantom moved = pp::transformed(sl, A, t);
  const V k(0.011, -0.007, 0.02);
  const cd expected = sl.fourier(A.transpose() * k, pd) * std::polar(1.0, -2 * kPi * k.dot(t));
  EXPECT_LT(std::abs(moved.fourier(k, pd) - expected), 1e-10 * std::abs(expected));
  EXPECT_THROW(pp::transformed(sl, 2 * A, t), pmc::Error);
}

TEST(Grid3, CentredPutsVoxelHalfNOnTheCentre) {
  const pp::Grid3 g = pp::Grid3::centred({256, 229, 32}, V(0.7, 0.7, 4), V(1, 2, 3));
  EXPECT_LT((g.position_mm(128, 114, 16) - V(1, 2, 3)).norm(), 1e-12);
  EXPECT_LT((g.position_mm(0, 0, 0) - V(1 - 128 * 0.7, 2 - 114 * 0.7, 3 - 64)).norm(), 1e-9);
}

// The tissue shares of one pass against one raster per tissue (rasterize is linear in the values):
// the same first tissue wherever it holds most of the value, its part within float rounding.
TEST(Rasterize, TissueSharesMatchOneRasterPerTissue) {
  for (const auto& name : {"pineapple", "ellipsoids"}) {
    const pp::Phantom ph = pp::make_phantom(name);
    const pp::Grid3 g = pp::Grid3::centred({48, 40, 40}, V(3.1, 3.3, 3.2), ph.bounds_mm().center());
    std::vector<double> values;
    for (size_t t = 0; t < ph.tissues.size(); ++t) values.push_back(0.3 + 0.1 * double(t));
    values[0] = 0;
    const auto shares = pp::rasterize_shares(ph, g, values, 3);
    const auto total = pp::rasterize(ph, g, values, 3);
    std::vector<std::vector<float>> per(values.size());
    for (size_t t = 0; t < values.size(); ++t) {
      std::vector<double> only(values.size(), 0.0);
      only[t] = values[t];
      per[t] = pp::rasterize(ph, g, only, 3);
    }
    size_t mixed = 0, checked = 0;
    for (size_t v = 0; v < g.size(); ++v) {
      if (total[v] == 0) continue;
      size_t best = 0;
      for (size_t t = 1; t < values.size(); ++t)
        if (std::abs(per[t][v]) > std::abs(per[best][v])) best = t;
      double second = 0;
      for (size_t t = 0; t < values.size(); ++t)
        if (t != best) second = std::max(second, double(std::abs(per[t][v])));
      if (double(std::abs(per[best][v])) - second < 1e-3 * double(std::abs(total[v])))
        continue;  // a tie
      ++checked;
      EXPECT_EQ(shares[v].tissue[0], best) << name << " voxel " << v;
      const double part = std::clamp(double(per[best][v]) / double(total[v]), 0.0, 1.0);
      EXPECT_NEAR(shares[v].first_share, part, 1e-5) << name << " voxel " << v;
      mixed += shares[v].tissue[0] != shares[v].tissue[1];
    }
    std::printf("%s: %zu voxels checked, %zu of two tissues\n", name, checked, mixed);
    EXPECT_GT(mixed, std::string(name) == "pineapple" ? 1000u : 0u) << name;  // few overlaps
  }
}
