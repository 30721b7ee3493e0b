#include <gtest/gtest.h>

#include <random>

#include "pmc/seqsim/nufft.hpp"
#include "test_util.hpp"

using pmc::seqsim::Nufft3;

namespace {

// Exact DTFT of the grid: F(u) = Σ_v f(v) e^{−i2π u·(v − n/2)}.
std::complex<double> dtft(const std::vector<std::complex<float>>& f, std::array<int, 3> n, const double u[3]) {
  std::complex<double> s = 0;
  for (int k = 0; k < n[2]; ++k)
    for (int j = 0; j < n[1]; ++j)
      for (int i = 0; i < n[0]; ++i) {
        const double ph = -2 * M_PI * (u[0] * (i - n[0] / 2) + u[1] * (j - n[1] / 2) + u[2] * (k - n[2] / 2));
        s += std::complex<double>(f[size_t(i + n[0] * (j + n[1] * k))]) * std::polar(1.0, ph);
      }
  return s;
}

}  // namespace

TEST(Nufft, MatchesExactDtftToOneInTenToTheFive) {
  const std::array<int, 3> n{19, 16, 11};  // odd and even sizes
  const int bases = 3;
  std::mt19937 rng(7);
  std::normal_distribution<float> g(0, 1);
  std::uniform_real_distribution<double> uu(-0.48, 0.48);
  std::vector<std::vector<std::complex<float>>> f(bases, std::vector<std::complex<float>>(size_t(n[0] * n[1] * n[2])));
  for (auto& b : f)
    for (auto& v : b) v = {g(rng), g(rng)};
  Nufft3 nufft(n, bases, 7, 2.0, 1);
  nufft.clear();
  for (int b = 0; b < bases; ++b) nufft.load_basis(b, f[size_t(b)].data());
  nufft.transform();
  std::vector<std::complex<double>> ref, got;
  for (int s = 0; s < 200; ++s) {
    const double u[3] = {uu(rng), uu(rng), uu(rng)};
    std::complex<float> out[bases];
    nufft.interpolate(u, 0, bases, out);
    for (int b = 0; b < bases; ++b) {
      ref.push_back(dtft(f[size_t(b)], n, u));
      got.push_back(out[b]);
    }
  }
  const auto e = seqsim_test::rel_error(got, ref);
  std::printf("NUFFT W=7 sigma=2 vs exact DTFT: normwise %.2e, max %.2e\n", e.norm, e.max);
  EXPECT_LE(e.norm, 1e-5);
  EXPECT_LE(e.max, 1e-5);
  // A sub-range of bases gives the same numbers as the full gather.
  const double u[3] = {0.1, -0.2, 0.3};
  std::complex<float> all[bases], one[1];
  nufft.interpolate(u, 0, bases, all);
  nufft.interpolate(u, 2, 1, one);
  EXPECT_EQ(all[2], one[0]);
}

TEST(Nufft, NarrowKernelIsMeasurablyWorse) {
  // The accuracy test can fail: a W = 3 kernel misses 1e-5 on the same data.
  const std::array<int, 3> n{12, 12, 12};
  std::mt19937 rng(3);
  std::normal_distribution<float> g(0, 1);
  std::vector<std::complex<float>> f(size_t(12 * 12 * 12));
  for (auto& v : f) v = {g(rng), g(rng)};
  Nufft3 nufft(n, 1, 3, 2.0, 1);
  nufft.clear();
  nufft.load_basis(0, f.data());
  nufft.transform();
  std::vector<std::complex<double>> ref, got;
  std::uniform_real_distribution<double> uu(-0.45, 0.45);
  for (int s = 0; s < 50; ++s) {
    const double u[3] = {uu(rng), uu(rng), uu(rng)};
    std::complex<float> out[1];
    nufft.interpolate(u, 0, 1, out);
    ref.push_back(dtft(f, n, u));
    got.push_back(out[0]);
  }
  EXPECT_GT(seqsim_test::rel_error(got, ref).norm, 1e-5);
}
