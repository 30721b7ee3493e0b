// FFTW planning from recon and seqsim on concurrent threads (pmc/core/fftw.hpp): each thread
// repeatedly makes, runs and destroys the plans one library makes — recon's inverse 3D transforms
// (estimated, cached and measured, with its wisdom file), seqsim's pruned pass plans (Nufft3) and
// its dipole-map transforms on FFTW's threads — and checks every result against a reference
// computed in double, while the others plan. Run under ThreadSanitizer in the tsan stage.
#include <gtest/gtest.h>
#include <stdlib.h>

#include <atomic>
#include <cmath>
#include <complex>
#include <filesystem>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "fft_plan.hpp"  // recon/src: the plans recon's reconstruction runs
#include "pmc/core/fftw.hpp"
#include "pmc/phantoms/phantom.hpp"
#include "pmc/seqsim/fine_object.hpp"
#include "pmc/seqsim/nufft.hpp"

namespace {

using cd = std::complex<double>;
using cf = std::complex<float>;
namespace recon = pmc::recon::detail;

// The data every transform runs on: fixed pseudo-random values, the same for every thread.
std::vector<cf> input(std::size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> g(0, 1);
  std::vector<cf> v(n);
  for (auto& x : v) x = {g(rng), g(rng)};
  return v;
}

// ‖a − b‖ / ‖b‖.
double rel_error(const std::vector<cd>& a, const std::vector<cd>& b) {
  double num = 0, den = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    num += std::norm(a[i] - b[i]);
    den += std::norm(b[i]);
  }
  return std::sqrt(num / den);
}

// recon's Ifft3Plan: the unnormalised inverse 3D DFT of a [nz][ny][nx] grid, at the kept columns.
struct ReconCase {
  std::array<int, 4> dims;  // {nz, ny, nx, keep}
  std::vector<cf> in;
  std::vector<cd> want;  // [z][y][kept x]
};

ReconCase recon_case(std::array<int, 4> dims, unsigned seed) {
  const int nz = dims[0], ny = dims[1], nx = dims[2], keep = dims[3], x0 = nx / 2 - keep / 2;
  ReconCase c{dims, input(std::size_t(nz * ny * nx), seed), {}};
  for (int z = 0; z < nz; ++z)
    for (int y = 0; y < ny; ++y)
      for (int x = x0; x < x0 + keep; ++x) {
        cd acc = 0;
        for (int zz = 0; zz < nz; ++zz)
          for (int yy = 0; yy < ny; ++yy)
            for (int xx = 0; xx < nx; ++xx) {
              const double phase =
                  2 * M_PI * (double(x * xx) / nx + double(y * yy) / ny + double(z * zz) / nz);
              acc += cd(c.in[std::size_t((zz * ny + yy) * nx + xx)]) * std::polar(1.0, phase);
            }
        c.want.push_back(acc);
      }
  return c;
}

// Runs the plan on the case's input and returns the error at the kept columns.
double run_recon(recon::Ifft3Plan& plan, const ReconCase& c) {
  const int nz = c.dims[0], ny = c.dims[1], nx = c.dims[2], keep = c.dims[3],
            x0 = nx / 2 - keep / 2;
  std::copy(c.in.begin(), c.in.end(), plan.buffer());
  plan.execute();
  std::vector<cd> got;
  for (int z = 0; z < nz; ++z)
    for (int y = 0; y < ny; ++y)
      for (int x = x0; x < x0 + keep; ++x)
        got.push_back(cd(plan.buffer()[std::size_t((z * ny + y) * nx + x)]));
  return rel_error(got, c.want);
}

// seqsim's Nufft3 (pruned pass plans): F_b(u) = Σ_v f_b(v) e^{−i2π u·(v − n/2)} at a few u.
struct NufftCase {
  std::array<int, 3> n{10, 9, 8};
  static constexpr int kBases = 2;
  std::vector<std::vector<cf>> f;
  std::vector<std::array<double, 3>> u;
  std::vector<cd> want;  // [sample][basis]
};

NufftCase nufft_case() {
  NufftCase c;
  const std::size_t voxels = std::size_t(c.n[0] * c.n[1] * c.n[2]);
  for (int b = 0; b < NufftCase::kBases; ++b) c.f.push_back(input(voxels, 11u + unsigned(b)));
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> r(-0.45, 0.45);
  for (int s = 0; s < 12; ++s) c.u.push_back({r(rng), r(rng), r(rng)});
  for (const auto& u : c.u)
    for (int b = 0; b < NufftCase::kBases; ++b) {
      cd acc = 0;
      for (int k = 0; k < c.n[2]; ++k)
        for (int j = 0; j < c.n[1]; ++j)
          for (int i = 0; i < c.n[0]; ++i) {
            const double phase =
                -2 * M_PI *
                (u[0] * (i - c.n[0] / 2) + u[1] * (j - c.n[1] / 2) + u[2] * (k - c.n[2] / 2));
            acc += cd(c.f[std::size_t(b)][std::size_t((k * c.n[1] + j) * c.n[0] + i)]) *
                   std::polar(1.0, phase);
          }
      c.want.push_back(acc);
    }
  return c;
}

struct NufftResult {
  double error;
  std::string plans;
};

NufftResult run_nufft(const NufftCase& c) {
  pmc::seqsim::Nufft3 nufft(c.n, NufftCase::kBases, 7, 2.0, 1);
  nufft.clear();
  for (int b = 0; b < NufftCase::kBases; ++b) nufft.load_basis(b, c.f[std::size_t(b)].data());
  nufft.transform();
  std::vector<cd> got;
  for (const auto& u : c.u) {
    cf out[NufftCase::kBases];
    nufft.interpolate(u.data(), 0, NufftCase::kBases, out);
    for (const cf& v : out) got.push_back(cd(v));
  }
  return {rel_error(got, c.want), nufft.fft_plans()};
}

// seqsim's dipole maps, planned on 3 of FFTW's threads: against a single-threaded reference.
double map_error(const std::array<std::vector<float>, 6>& got,
                 const std::array<std::vector<float>, 6>& want) {
  double worst = 0;
  for (std::size_t m = 0; m < 6; ++m) {
    std::vector<cd> a(got[m].begin(), got[m].end()), b(want[m].begin(), want[m].end());
    worst = std::max(worst, rel_error(a, b));
  }
  return worst;
}

class FftwPlanning : public ::testing::Test {
 protected:
  void SetUp() override {
    // recon's wisdom file goes to a directory of this test's own.
    cache_ = std::filesystem::temp_directory_path() /
             ("pmc_test_core_fftw_" + std::to_string(::getpid()));
    std::filesystem::create_directories(cache_);
    ::setenv("XDG_CACHE_HOME", cache_.c_str(), 1);
  }
  void TearDown() override {
    ::unsetenv("XDG_CACHE_HOME");
    std::filesystem::remove_all(cache_);
  }
  std::filesystem::path cache_;
};

TEST_F(FftwPlanning, ReconAndSeqsimPlanConcurrently) {
  // Sizes no two libraries share, so that the measured wisdom recon records never decides an
  // estimated seqsim plan.
  const std::vector<ReconCase> fresh{recon_case({4, 6, 20, 10}, 1), recon_case({6, 4, 12, 6}, 2)};
  const ReconCase cached = recon_case({3, 5, 30, 14}, 3), measured = recon_case({5, 3, 18, 8}, 4);
  const NufftCase nu = nufft_case();
  const pmc::phantoms::Phantom sphere = pmc::phantoms::make_phantom("sphere");
  const pmc::phantoms::Grid3 grid =
      pmc::phantoms::Grid3::centred({14, 12, 10}, Eigen::Vector3d(16, 16, 16));
  const auto maps_want = pmc::seqsim::dipole_maps(sphere, grid, 1);

  double peak = 0;
  for (const auto& m : maps_want)
    for (float v : m) peak = std::max(peak, std::abs(double(v)));
  ASSERT_GT(peak, 1e-3);  // the reference is not all zero

  constexpr int kRounds = 8;
  std::atomic<int> failures{0};
  std::vector<std::string> notes(4);  // the first failure of each thread
  auto fail = [&](int t, const std::string& what) {
    failures.fetch_add(1);
    if (notes[std::size_t(t)].empty()) notes[std::size_t(t)] = what;
  };
  std::vector<std::thread> threads;
  auto start = [&](int t, auto body) {
    threads.emplace_back([&, t, body] {
      try {
        body();
      } catch (const std::exception& e) {
        fail(t, std::string("exception: ") + e.what());
      }
    });
  };
  // Thread 0: recon's estimated plans, made and destroyed every round, and its cached plan.
  start(0, [&] {
    for (int r = 0; r < kRounds; ++r) {
      for (const ReconCase& c : fresh) {
        recon::Ifft3Plan plan(c.dims, false);
        if (const double e = run_recon(plan, c); !(e < 1e-5))
          fail(0, "recon estimated plan: error " + std::to_string(e));
      }
      auto plan = recon::cached_ifft3(cached.dims);
      std::lock_guard<std::mutex> lock(plan->mutex());
      if (const double e = run_recon(*plan, cached); !(e < 1e-5))
        fail(0, "recon cached plan: error " + std::to_string(e));
    }
  });
  // Thread 1: recon's measured plans (FFTW_MEASURE, then the wisdom file written).
  start(1, [&] {
    for (int r = 0; r < kRounds; ++r) {
      auto plan = recon::measure_ifft3(measured.dims);
      std::lock_guard<std::mutex> lock(plan->mutex());
      if (const double e = run_recon(*plan, measured); !(e < 1e-5))
        fail(1, "recon measured plan: error " + std::to_string(e));
    }
  });
  // Thread 2: seqsim's pruned pass plans, single-threaded whatever the others set.
  start(2, [&] {
    for (int r = 0; r < 2 * kRounds; ++r) {
      const NufftResult got = run_nufft(nu);
      if (!(got.error < 1e-5)) fail(2, "seqsim Nufft3: error " + std::to_string(got.error));
      if (got.plans.find("thr") != std::string::npos)
        fail(2, "seqsim Nufft3: a pass plan got FFTW's threads: " + got.plans);
    }
  });
  // Thread 3: seqsim's dipole maps on FFTW's threads.
  start(3, [&] {
    for (int r = 0; r < kRounds; ++r) {
      const double e = map_error(pmc::seqsim::dipole_maps(sphere, grid, 3), maps_want);
      if (!(e < 1e-5)) fail(3, "seqsim dipole maps: error " + std::to_string(e));
    }
  });
  for (auto& t : threads) t.join();
  EXPECT_EQ(failures.load(), 0) << notes[0] << "\n"
                                << notes[1] << "\n"
                                << notes[2] << "\n"
                                << notes[3];
  EXPECT_TRUE(std::filesystem::exists(recon::wisdom_path())) << recon::wisdom_path();
}

// The thread count given for a plan is that plan's only: the planner's own setting is left as it
// was, and a single-threaded plan made after a threaded one has no threads.
TEST(FftwPlan, ThreadCountIsPerPlan) {
  std::vector<cf> a(64 * 64 * 16), b(a.size());
  auto* pa = reinterpret_cast<fftwf_complex*>(a.data());
  auto* pb = reinterpret_cast<fftwf_complex*>(b.data());
  const int before = fftwf_planner_nthreads();
  const pmc::core::fftw::Plan threaded = pmc::core::fftw::make_plan(
      2, [&] { return fftwf_plan_dft_3d(16, 64, 64, pa, pb, FFTW_FORWARD, FFTW_ESTIMATE); });
  const pmc::core::fftw::Plan single = pmc::core::fftw::make_plan(
      1, [&] { return fftwf_plan_dft_3d(16, 64, 64, pa, pb, FFTW_FORWARD, FFTW_ESTIMATE); });
  ASSERT_TRUE(threaded);
  ASSERT_TRUE(single);
  EXPECT_EQ(fftwf_planner_nthreads(), before);
  EXPECT_NE(threaded.describe().find("thr"), std::string::npos) << threaded.describe();
  EXPECT_EQ(single.describe().find("thr"), std::string::npos) << single.describe();
}

// Plans made at the same time on two threads, one with FFTW's threads and one without: each gets
// its own count (the count is planner-global in FFTW, so setting it and planning must be one step
// under the lock).
TEST(FftwPlan, ConcurrentPlansKeepTheirThreadCounts) {
  constexpr int kPlans = 400;
  std::vector<cf> a(32 * 32 * 16), b(a.size()), c(20 * 32), d(c.size());
  auto* pa = reinterpret_cast<fftwf_complex*>(a.data());
  auto* pb = reinterpret_cast<fftwf_complex*>(b.data());
  auto* pc = reinterpret_cast<fftwf_complex*>(c.data());
  auto* pd = reinterpret_cast<fftwf_complex*>(d.data());
  std::atomic<int> threaded_without{0}, single_with{0};
  std::thread threaded([&] {
    for (int i = 0; i < kPlans; ++i) {
      const auto p = pmc::core::fftw::make_plan(
          2, [&] { return fftwf_plan_dft_3d(16, 32, 32, pa, pb, FFTW_FORWARD, FFTW_ESTIMATE); });
      if (p.describe().find("thr") == std::string::npos) threaded_without.fetch_add(1);
    }
  });
  std::thread single([&] {
    // seqsim's pass-plan layout (pruned_fft.cpp): 32 contiguous transforms of length 20.
    const fftwf_iodim dim{20, 1, 1}, vec{32, 20, 20};
    for (int i = 0; i < kPlans; ++i) {
      const auto p = pmc::core::fftw::make_plan(1, [&] {
        return fftwf_plan_guru_dft(1, &dim, 1, &vec, pc, pd, FFTW_FORWARD, FFTW_ESTIMATE);
      });
      if (p.describe().find("thr") != std::string::npos) single_with.fetch_add(1);
    }
  });
  threaded.join();
  single.join();
  EXPECT_EQ(threaded_without.load(), 0) << "of " << kPlans << " 2-thread plans";
  EXPECT_EQ(single_with.load(), 0) << "of " << kPlans << " single-threaded plans";
}

// Move-only ownership: a moved-from Plan is empty, reset() empties it, a failed plan is empty.
TEST(FftwPlan, OwnershipMovesAndFailureIsEmpty) {
  std::vector<cf> a(32);
  auto* p = reinterpret_cast<fftwf_complex*>(a.data());
  pmc::core::fftw::Plan x = pmc::core::fftw::make_plan(
      1, [&] { return fftwf_plan_dft_1d(32, p, p, FFTW_FORWARD, FFTW_ESTIMATE); });
  ASSERT_TRUE(x);
  const fftwf_plan raw = x.get();
  pmc::core::fftw::Plan y = std::move(x);
  EXPECT_FALSE(x);  // NOLINT(bugprone-use-after-move): the moved-from state is the point
  EXPECT_EQ(y.get(), raw);
  y.reset();
  EXPECT_FALSE(y);
  EXPECT_EQ(y.describe(), "");
  // FFTW_WISDOM_ONLY without wisdom for the problem: FFTW returns no plan.
  const pmc::core::fftw::Plan none = pmc::core::fftw::make_plan(1, [&] {
    return fftwf_plan_dft_1d(27, p, p, FFTW_FORWARD, FFTW_MEASURE | FFTW_WISDOM_ONLY);
  });
  EXPECT_FALSE(none);
  // An exception from the callback leaves the planner as it was.
  const int before = fftwf_planner_nthreads();
  EXPECT_THROW(pmc::core::fftw::make_plan(2, []() -> fftwf_plan { throw std::runtime_error("x"); }),
               std::runtime_error);
  EXPECT_EQ(fftwf_planner_nthreads(), before);
}

}  // namespace
