#include <gtest/gtest.h>

#include <fftw3.h>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cstdint>
#include <random>

#include "pmc/seqsim/engine.hpp"
#include "pmc/seqsim/nufft.hpp"
#include "test_util.hpp"

using pmc::seqsim::Nufft3;

namespace {

// Exact DTFT of the grid: F(u) = Σ_v f(v) e^{−i2π u·(v − n/2)}.
std::complex<double> dtft(const std::vector<std::complex<float>>& f, std::array<int, 3> n,
                          const double u[3]) {
  std::complex<double> s = 0;
  for (int k = 0; k < n[2]; ++k)
    for (int j = 0; j < n[1]; ++j)
      for (int i = 0; i < n[0]; ++i) {
        const double ph =
            -2 * M_PI * (u[0] * (i - n[0] / 2) + u[1] * (j - n[1] / 2) + u[2] * (k - n[2] / 2));
        s += std::complex<double>(f[size_t(i + n[0] * (j + n[1] * k))]) * std::polar(1.0, ph);
      }
  return s;
}

using Bases = std::vector<std::vector<std::complex<float>>>;

// `bases` grids of Gaussian noise on the NUFFT's fine grid, loaded (after a clear) and transformed.
Bases load_random(Nufft3& nufft, int bases, std::mt19937& rng) {
  const auto& n = nufft.n();
  std::normal_distribution<float> g(0, 1);
  Bases f(size_t(bases), std::vector<std::complex<float>>(size_t(n[0] * n[1] * n[2])));
  for (auto& b : f)
    for (auto& v : b) v = {g(rng), g(rng)};
  nufft.clear();
  for (int b = 0; b < bases; ++b) nufft.load_basis(b, f[size_t(b)].data());
  nufft.transform();
  return f;
}

// The gather of every basis at `samples` random u (|u_a| ≤ umax) against the exact DTFT.
seqsim_test::Err versus_dtft(const Nufft3& nufft, const Bases& f, std::mt19937& rng, double umax,
                             int samples) {
  std::uniform_real_distribution<double> uu(-umax, umax);
  std::vector<std::complex<double>> ref, got;
  std::vector<std::complex<float>> out(f.size());
  for (int s = 0; s < samples; ++s) {
    const double u[3] = {uu(rng), uu(rng), uu(rng)};
    nufft.interpolate(u, 0, int(f.size()), out.data());
    for (size_t b = 0; b < f.size(); ++b) {
      ref.push_back(dtft(f[b], nufft.n(), u));
      got.push_back(out[b]);
    }
  }
  return seqsim_test::rel_error(got, ref);
}

}  // namespace

TEST(Nufft, MatchesExactDtftToOneInTenToTheFive) {
  const std::array<int, 3> n{19, 16, 11};  // odd and even sizes
  const int bases = 3;
  std::mt19937 rng(7);
  Nufft3 nufft(n, bases, 7, 2.0, 1);
  const Bases f = load_random(nufft, bases, rng);
  const auto e = versus_dtft(nufft, f, rng, 0.48, 200);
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
  Nufft3 nufft(n, 1, 3, 2.0, 1);
  const Bases f = load_random(nufft, 1, rng);
  EXPECT_GT(versus_dtft(nufft, f, rng, 0.45, 50).norm, 1e-5);
}

// Rotated readout lines (up to ±20° about random axes) through a narrow band of ky, kz: the rows
// their gathers read are marked; the pruned transform, in either pass order, must equal the full
// one on all of them.
static void expect_pruned_equals_full(Nufft3::PassOrder order) {
  const std::array<int, 3> n{30, 24, 17};
  const int bases = 3;
  std::mt19937 rng(11);
  std::normal_distribution<double> g(0, 1);
  std::uniform_real_distribution<double> uu(-0.45, 0.45);
  std::vector<std::complex<float>> f(size_t(n[0] * n[1] * n[2]));
  Nufft3 full(n, bases, 7, 2.0, 2), pruned(n, bases, 7, 2.0, 2);
  full.clear();
  pruned.clear();
  for (int b = 0; b < bases; ++b) {
    for (auto& v : f) v = {float(g(rng)), float(g(rng))};
    full.load_basis(b, f.data());
    pruned.load_basis(b, f.data());
  }
  const auto& m = full.oversampled();
  std::vector<std::uint8_t> rows(size_t(m[1]) * size_t(m[2]), 0);
  std::vector<std::array<double, 3>> samples;
  for (int line = 0; line < 6; ++line) {
    const Eigen::Vector3d axis = Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
    const Eigen::Matrix3d R =
        Eigen::AngleAxisd(0.35 * (2 * (line % 2) - 1) * std::abs(g(rng)) / 2, axis)
            .toRotationMatrix();
    const Eigen::Vector3d k0(-0.45, 0.05 * uu(rng), 0.05 * uu(rng));
    for (int s = 0; s < 64; ++s) {
      const Eigen::Vector3d k = R * (k0 + Eigen::Vector3d(0.9 * s / 63, 0, 0));
      samples.push_back({k.x(), k.y(), k.z()});
      pruned.mark_rows(pruned.first_row_taps(samples.back().data()), rows.data());
    }
  }
  full.transform();
  pruned.transform(rows.data(), order);
  const size_t row = size_t(full.pitch()) * bases,
               used = size_t(m[0]) * bases;  // the rest of a row is padding
  size_t marked = 0, differing_unmarked = 0;
  double worst = 0, scale = 0;
  for (size_t r = 0; r < rows.size(); ++r)
    for (size_t i = 0; i < used; ++i) {
      const std::complex<float> a = full.data()[r * row + i], b = pruned.data()[r * row + i];
      scale = std::max(scale, double(std::abs(a)));
      if (rows[r])
        worst = std::max(worst, double(std::abs(a - b)));
      else
        differing_unmarked += a != b;
    }
  for (std::uint8_t r : rows) marked += r;
  std::printf(
      "pruned FFT (order %d): %zu of %zu rows marked, worst difference on them %.2e of max %.2e\n",
      int(order), marked, rows.size(), worst, scale);
  EXPECT_GT(marked, 0u);
  EXPECT_LT(marked, rows.size() / 2);  // a real pruning
  EXPECT_GT(differing_unmarked, 0u);   // the other rows were indeed not transformed
  EXPECT_LE(worst, 1e-6 * scale);
  for (const auto& u : samples) {  // and so are the gathers
    std::complex<float> a[bases], b[bases];
    full.interpolate(u.data(), 0, bases, a);
    pruned.interpolate(u.data(), 0, bases, b);
    for (int q = 0; q < bases; ++q) ASSERT_LE(std::abs(a[q] - b[q]), 1e-6 * scale);
  }
}

TEST(Nufft, PrunedTransformEqualsFullOnEveryRowItsLinesRead) {
  expect_pruned_equals_full(Nufft3::PassOrder::automatic);
  expect_pruned_equals_full(Nufft3::PassOrder::z_first);
  expect_pruned_equals_full(Nufft3::PassOrder::y_first);
}

TEST(Nufft, LineAlongXMatchesThePerSampleGatherAndTheDtft) {
  // A readout along x (fixed u_y, u_z; u_x across the whole band, so its x taps wrap around the
  // oversampled grid's edge): the contracted (y, z) taps give the per-sample gather's values up to
  // float rounding, for every basis and for a sub-range of them.
  const std::array<int, 3> n{21, 14, 9};
  const int bases = 4;
  std::mt19937 rng(11);
  Nufft3 nufft(n, bases, 7, 2.0, 1);
  const Bases f = load_random(nufft, bases, rng);
  for (const auto& yz : {std::array<double, 2>{0.0, 0.0}, {-0.31, 0.47}, {0.45, -0.2}}) {
    const int samples = 60;
    const double ux0 = -0.46, dux = 0.92 / (samples - 1);
    const int lo = nufft.first_x_tap(ux0), hi = nufft.first_x_tap(ux0 + (samples - 1) * dux);
    Nufft3::XLine line;
    nufft.contract_yz(yz[0], yz[1], lo, hi - lo + nufft.width(), line);
    std::vector<std::complex<double>> per_sample, along, ref;
    for (int s = 0; s < samples; ++s) {
      const double u[3] = {ux0 + s * dux, yz[0], yz[1]};
      std::complex<float> a[bases], b[bases], part[2];
      nufft.interpolate(u, 0, bases, a);
      nufft.interpolate_x(line, u[0], 0, bases, b);
      nufft.interpolate_x(line, u[0], 1, 2, part);
      EXPECT_EQ(part[0], b[1]);
      EXPECT_EQ(part[1], b[2]);
      for (int k = 0; k < bases; ++k) {
        per_sample.push_back(a[k]);
        along.push_back(b[k]);
        ref.push_back(dtft(f[size_t(k)], n, u));
      }
    }
    const auto e = seqsim_test::rel_error(along, per_sample),
               d = seqsim_test::rel_error(along, ref);
    std::printf(
        "line along x at u_y %.2f, u_z %.2f: vs per-sample gather %.2e (max %.2e), vs DTFT %.2e\n",
        yz[0], yz[1], e.norm, e.max, d.norm);
    EXPECT_LE(e.norm, 1e-6);
    EXPECT_LE(e.max, 1e-6);
    EXPECT_LE(d.norm, 1e-5);
  }
}

TEST(Nufft, EngineDefaultsMatchExactDtftToOneInTenToTheFive) {
  // The production setting (EngineOptions' kernel width and oversampling), on odd and even sizes.
  const pmc::seqsim::EngineOptions o;
  const std::array<int, 3> n{19, 16, 11};
  std::mt19937 rng(5);
  Nufft3 nufft(n, 1, o.accuracy.kernel_width, o.accuracy.sigma, 1);
  const Bases f = load_random(nufft, 1, rng);
  const auto e = versus_dtft(nufft, f, rng, 0.46, 300);  // the fine grid keeps |u| ≤ 1/2.2
  std::printf("NUFFT W=%d sigma=%.2f (engine defaults) vs exact DTFT: normwise %.2e, max %.2e\n",
              o.accuracy.kernel_width, o.accuracy.sigma, e.norm, e.max);
  EXPECT_LE(e.norm, 1e-5);
  EXPECT_LE(e.max, 1e-5);
}

TEST(Nufft, ReusedGridMemoryGivesTheSameSamplesAsFreshMemory) {
  // A destroyed Nufft3 leaves its grid to the next one: poison all of it (NaN everywhere, the
  // padding too), and the next transform and gather (full, and pruned to a few rows) must give
  // exactly what the same work gives on freshly allocated memory.
  const std::array<int, 3> n{20, 16, 11};
  const int bases = 3;
  const double u[3] = {0.21, -0.13, 0.05};
  auto run = [&](bool poisoned_reuse, const std::complex<float>** where) {
    if (poisoned_reuse) {
      Nufft3 first(n, bases, 7, 2.0, 2);
      const auto& m = first.oversampled();
      float* g = reinterpret_cast<float*>(const_cast<std::complex<float>*>(first.data()));
      std::fill_n(g, size_t(first.pitch()) * size_t(m[1]) * size_t(m[2]) * bases * 2 + 16,
                  std::nanf(""));
    } else {
      pmc::seqsim::release_grid_memory();
    }
    Nufft3 nufft(n, bases, 7, 2.0, 2);
    *where = nufft.data();
    std::mt19937 rng(5);
    load_random(nufft, bases, rng);
    std::vector<std::complex<float>> out(bases * 2);
    nufft.interpolate(u, 0, bases, out.data());
    // and a pruned transform of the rows this sample reads, on the same grid
    nufft.clear();
    rng.seed(6);
    std::normal_distribution<float> g(0, 1);
    std::vector<std::complex<float>> f(size_t(n[0] * n[1] * n[2]));
    for (int b = 0; b < bases; ++b) {
      for (auto& v : f) v = {g(rng), g(rng)};
      nufft.load_basis(b, f.data());
    }
    const auto& m = nufft.oversampled();
    std::vector<std::uint8_t> rows(size_t(m[1]) * size_t(m[2]), 0);
    nufft.mark_rows(nufft.first_row_taps(u), rows.data());
    nufft.transform(rows.data());
    nufft.interpolate(u, 0, bases, out.data() + bases);
    return out;
  };
  const std::complex<float>* fresh_at = nullptr;
  const std::complex<float>* reused_at = nullptr;
  const auto fresh = run(false, &fresh_at);
  const auto reused = run(true, &reused_at);
  pmc::seqsim::release_grid_memory();
  ASSERT_EQ(fresh.size(), reused.size());
  for (size_t i = 0; i < fresh.size(); ++i) {
    EXPECT_TRUE(std::isfinite(reused[i].real()) && std::isfinite(reused[i].imag())) << i;
    EXPECT_EQ(fresh[i], reused[i]) << i;
  }
  // the reuse itself: a destroyed grid's block goes to the next Nufft3 it is large enough for
  const void* first_at = nullptr;
  {
    Nufft3 x(n, bases, 7, 2.0, 2);
    first_at = x.data();
  }
  {
    Nufft3 y(std::array<int, 3>{10, 8, 6}, bases, 7, 2.0, 2);
    EXPECT_EQ(static_cast<const void*>(y.data()), first_at);
  }
  pmc::seqsim::release_grid_memory();
  (void)fresh_at;
  (void)reused_at;
}

TEST(Nufft, TransformDoesNotDependOnTheFftwPlannerThreadsSetElsewhere) {
  // A planner thread count set elsewhere in the process (FFTW's global fftwf_plan_with_nthreads)
  // must not reach the engine's pass plans: they stay single-threaded (its passes already run on
  // their own workers; core/fftw.hpp sets each plan's count) and give the same bits.
  const std::array<int, 3> n{24, 18, 12};
  const double u[3] = {0.17, -0.29, 0.08};
  std::string plans;
  auto sample = [&] {
    Nufft3 nufft(n, 2, 7, 2.0, 2);
    plans = nufft.fft_plans();
    std::mt19937 rng(3);
    load_random(nufft, 2, rng);
    std::complex<float> out[2];
    nufft.interpolate(u, 0, 2, out);
    return std::array<std::complex<float>, 2>{out[0], out[1]};
  };
  const int before = fftwf_planner_nthreads();
  const auto single = sample();
  fftwf_init_threads();
  fftwf_plan_with_nthreads(2);
  const auto after_recon = sample();
  EXPECT_FALSE(plans.empty());
  EXPECT_EQ(plans.find("thr"), std::string::npos) << plans;  // FFTW names threaded plans dft-thr-…
  EXPECT_EQ(fftwf_planner_nthreads(), 2);  // the setting is the caller's and is left as it was
  fftwf_plan_with_nthreads(before);
  EXPECT_EQ(single[0], after_recon[0]);
  EXPECT_EQ(single[1], after_recon[1]);
}

// Rows padded to the measured fast offset between rows: a 640-point row of 8 bases (40 KiB, a whole
// number of 4 KiB pages) is padded, by at most min(32, Mx/10) points; the grid indexes by the
// pitch.
TEST(Nufft, RowPitchAvoidsRowStridesOfWholePagesAndStaysClose) {
  const int p = Nufft3::row_pitch(640, 8);
  EXPECT_GT(p, 640);
  EXPECT_NE(size_t(p) * 8 * 8 % 4096, 0u);
  for (int mx : {16, 40, 121, 384, 625, 640, 675, 768, 1024})
    for (int bases : {1, 4, 8, 12, 32}) {
      const int q = Nufft3::row_pitch(mx, bases);
      EXPECT_GE(q, mx);
      EXPECT_LE(q, mx + std::min(32, mx / 10));
    }
  Nufft3 small({20, 14, 9}, 3, 7, 2.0, 1);
  EXPECT_EQ(small.pitch(), Nufft3::row_pitch(small.oversampled()[0], 3));
  EXPECT_EQ(small.bytes(),
            size_t(small.pitch()) * small.oversampled()[1] * small.oversampled()[2] * 3 * 8);
}
