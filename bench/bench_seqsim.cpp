// Engine throughput at the default accuracy (W = 7, σ = 2), in samples per second (wall) per coil;
// the CPU column is the whole process (all threads).
#include <benchmark/benchmark.h>

#include <fftw3.h>

#include "pmc/core/fftw.hpp"
#include "pmc/phantoms/phantom.hpp"
#include "pmc/seqsim/engine.hpp"
#include "pmc/seqsim/nufft.hpp"

using namespace pmc;

namespace {

void run(benchmark::State& state, const std::string& protocol, const std::string& effects,
         int coils) {
  const seqsim::Protocol p = seqsim::preset_protocol(protocol);
  const seqsim::ScanPlan plan = seqsim::plan_fixed(p, {}, Eigen::Matrix3d::Identity());
  const phantoms::Phantom ph = phantoms::make_phantom("pineapple");
  const auto scanner = phantoms::ScannerGeometry::defaults(std::max(coils, 1));
  seqsim::EngineOptions o;
  o.physics.effects = seqsim::Effects::parse(effects);
  o.physics.n_coils = coils;
  seqsim::EngineStats st;
  for (auto _ : state)
    benchmark::DoNotOptimize(seqsim::simulate(plan, ph, scanner, o, &st).data.data());
  const double per_coil =
      double(p.n_lines()) * p.n_readout() * (o.physics.effects.coils ? coils : 1);
  state.counters["samples_per_s_per_coil"] =
      benchmark::Counter(per_coil, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["gather_s"] = st.seconds_gather;
  state.counters["fft_s"] = st.seconds_fft;
  state.counters["fill_s"] = st.seconds_fill;
  state.counters["raster_s"] = st.seconds_raster;
}

// One node's FFT of 4 interleaved bases on fig9's fine grid (304×189×59 → 625×384×120): the pruned
// 1D passes of Nufft3 against one full 3D FFTW plan of the same zero-padded grid.
constexpr std::array<int, 3> kFig9Fine{304, 189, 59};
void BM_Fig9FftPruned(benchmark::State& state) {
  seqsim::Nufft3 nufft(kFig9Fine, 4, 7, 2.0, 2);
  nufft.clear();
  for (auto _ : state) nufft.transform();
}
// One time node of fig9-moderate's FFT (2 coils × 4 segments = 8 bases, its 337×200×64 fine grid):
// its lines span a few phase encodes, so the rows read are a band of 25 y values × the ~71 z rows
// of the partitions (y first) — the per-node cost of a moving scan. Arg(1): every row (a single
// node, z first).
void BM_Fig9ModerateNodeFft(benchmark::State& state) {
  seqsim::Nufft3 nufft({337, 200, 64}, 8, 7, 2.0, 2);
  const auto m = nufft.oversampled();
  std::vector<std::uint8_t> rows(size_t(m[1]) * size_t(m[2]), state.range(0) ? 1 : 0);
  if (!state.range(0))
    for (int z = 0; z < m[2]; ++z)
      for (int y = 100; y < 125; ++y)
        if (z <= 35 || z >= m[2] - 35) rows[size_t(y) + size_t(m[1]) * size_t(z)] = 1;
  nufft.clear();
  for (auto _ : state) nufft.transform(rows.data());
}
BENCHMARK(BM_Fig9ModerateNodeFft)
    ->Arg(0)
    ->Arg(1)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(4)
    ->MeasureProcessCPUTime()
    ->UseRealTime();
void BM_Fig9FftFull3d(benchmark::State& state) {
  const auto m = seqsim::Nufft3::oversampled_size(kFig9Fine, 2.0, 7, nullptr);
  const int B = 4, dims[3] = {m[2], m[1], m[0]};
  const size_t count = size_t(m[0]) * size_t(m[1]) * size_t(m[2]) * B;
  auto* g = static_cast<fftwf_complex*>(fftwf_malloc(count * sizeof(fftwf_complex)));
  core::fftw::Plan plan = core::fftw::make_plan(2, [&] {
    return fftwf_plan_many_dft(3, dims, B, g, nullptr, B, 1, g, nullptr, B, 1, FFTW_FORWARD,
                               FFTW_ESTIMATE);
  });
  std::fill_n(reinterpret_cast<float*>(g), 2 * count, 0.0f);
  for (auto _ : state) plan.execute();
  plan.reset();
  fftwf_free(g);
}

// The kernel gather of one chunk (12 interleaved bases, 2 segments × 3 coils read per sample) on
// fig9's grid along 64 readout lines of 512 samples, oblique by a few degrees.
void BM_Fig9Gather(benchmark::State& state) {
  seqsim::Nufft3 nufft(kFig9Fine, 12, 7, 2.0, 2);
  nufft.clear();
  nufft.transform();
  std::vector<std::complex<float>> out(6);
  for (auto _ : state)
    for (int l = 0; l < 64; ++l)
      for (int n = 0; n < 512; ++n) {
        const double x = (n - 256) / 512.0 * 0.9, y = (l - 32) / 64.0 * 0.8;
        const double u[3] = {x * 0.999 + 0.03 * y, y, 0.05 * x - 0.2};
        nufft.interpolate(u, 3 * (n / 171), 6, out.data());
        benchmark::DoNotOptimize(out.data());
      }
  state.counters["samples_per_s"] =
      benchmark::Counter(64 * 512, benchmark::Counter::kIsIterationInvariantRate);
}

// The gather as a scan does it: readouts in acquisition order (phase outer, partition inner) on
// fig9's grid, tilted 0.05° (a tracker-corrected still object: not along x, so per-sample taps),
// reading 2 segments × C coils of a chunk of 4 segments × C coils (C = 1, 2, 3: the 8×1×4, 4×2×4
// and 3×3×4 chunk layouts of reproduce's scans).
void BM_GatherInOrder(benchmark::State& state) {
  const int C = int(state.range(0)), B = 4 * C;
  seqsim::Nufft3 nufft(kFig9Fine, B, 7, 2.0, 2);
  nufft.clear();
  nufft.transform();
  const auto m = nufft.oversampled();
  std::vector<std::complex<float>> out(size_t(2 * C));
  const double tilt = 0.05 * M_PI / 180;
  const int lines = 96, samples = 512;
  for (auto _ : state)
    for (int l = 0; l < lines; ++l) {
      const double uy = (l / 32 - 1) * 1.0 / m[1] * 1.9, uz = (l % 32 - 16) * 1.9 / m[2];
      for (int n = 0; n < samples; ++n) {
        const double x = (n - samples / 2) / double(samples) * 0.88;
        const double u[3] = {x, uy + tilt * x, uz - 0.7 * tilt * x};
        nufft.interpolate(u, C * (n * 3 / samples), 2 * C, out.data());
        benchmark::DoNotOptimize(out.data());
      }
    }
  state.counters["samples_per_s"] =
      benchmark::Counter(double(lines) * samples, benchmark::Counter::kIsIterationInvariantRate);
}

void BM_QuickNoEffects(benchmark::State& s) { run(s, "quick", "none", 1); }
void BM_QuickAllEffects8Coils(benchmark::State& s) { run(s, "quick", "all", 8); }
void BM_Fig9NoEffects(benchmark::State& s) { run(s, "fig9", "none", 1); }

}  // namespace

BENCHMARK(BM_Fig9FftPruned)
    ->Unit(benchmark::kSecond)
    ->Iterations(2)
    ->MeasureProcessCPUTime()
    ->UseRealTime();
BENCHMARK(BM_Fig9FftFull3d)
    ->Unit(benchmark::kSecond)
    ->Iterations(2)
    ->MeasureProcessCPUTime()
    ->UseRealTime();
BENCHMARK(BM_Fig9Gather)->Unit(benchmark::kMillisecond)->Iterations(3);
BENCHMARK(BM_GatherInOrder)->Arg(1)->Arg(2)->Arg(3)->Unit(benchmark::kMillisecond)->Iterations(40);
BENCHMARK(BM_QuickNoEffects)
    ->Unit(benchmark::kSecond)
    ->Iterations(2)
    ->MeasureProcessCPUTime()
    ->UseRealTime();
BENCHMARK(BM_QuickAllEffects8Coils)
    ->Unit(benchmark::kSecond)
    ->Iterations(1)
    ->MeasureProcessCPUTime()
    ->UseRealTime();
BENCHMARK(BM_Fig9NoEffects)
    ->Unit(benchmark::kSecond)
    ->Iterations(1)
    ->MeasureProcessCPUTime()
    ->UseRealTime();
BENCHMARK_MAIN();
