// Engine throughput at the default accuracy (W = 7, σ = 2), in samples per second per coil.
#include <benchmark/benchmark.h>

#include <fftw3.h>

#include "pmc/phantoms/phantom.hpp"
#include "pmc/seqsim/engine.hpp"
#include "pmc/seqsim/nufft.hpp"

using namespace pmc;

namespace {

void run(benchmark::State& state, const std::string& protocol, const std::string& effects, int coils) {
  const seqsim::Protocol p = seqsim::preset_protocol(protocol);
  const seqsim::ScanPlan plan = seqsim::plan_fixed(p, {}, Eigen::Matrix3d::Identity());
  const phantoms::Phantom ph = phantoms::make_phantom("pineapple");
  const auto scanner = phantoms::ScannerGeometry::defaults(std::max(coils, 1));
  seqsim::EngineOptions o;
  o.effects = seqsim::Effects::parse(effects);
  o.n_coils = coils;
  seqsim::EngineStats st;
  for (auto _ : state) benchmark::DoNotOptimize(seqsim::simulate(plan, ph, scanner, o, &st).data.data());
  const double per_coil = double(p.n_lines()) * p.n_readout() * (o.effects.coils ? coils : 1);
  state.counters["samples_per_s_per_coil"] = benchmark::Counter(per_coil, benchmark::Counter::kIsIterationInvariantRate);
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
void BM_Fig9FftFull3d(benchmark::State& state) {
  const auto m = seqsim::Nufft3::oversampled_size(kFig9Fine, 2.0, 7);
  const int B = 4, dims[3] = {m[2], m[1], m[0]};
  const size_t count = size_t(m[0]) * size_t(m[1]) * size_t(m[2]) * B;
  auto* g = static_cast<fftwf_complex*>(fftwf_malloc(count * sizeof(fftwf_complex)));
  fftwf_init_threads();
  fftwf_plan_with_nthreads(2);
  fftwf_plan plan = fftwf_plan_many_dft(3, dims, B, g, nullptr, B, 1, g, nullptr, B, 1, FFTW_FORWARD, FFTW_ESTIMATE);
  std::fill_n(reinterpret_cast<float*>(g), 2 * count, 0.0f);
  for (auto _ : state) fftwf_execute(plan);
  fftwf_destroy_plan(plan);
  fftwf_free(g);
}

void BM_QuickNoEffects(benchmark::State& s) { run(s, "quick", "none", 1); }
void BM_QuickAllEffects8Coils(benchmark::State& s) { run(s, "quick", "all", 8); }
void BM_Fig9NoEffects(benchmark::State& s) { run(s, "fig9", "none", 1); }

}  // namespace

BENCHMARK(BM_Fig9FftPruned)->Unit(benchmark::kSecond)->Iterations(2)->MeasureProcessCPUTime()->UseRealTime();
BENCHMARK(BM_Fig9FftFull3d)->Unit(benchmark::kSecond)->Iterations(2)->MeasureProcessCPUTime()->UseRealTime();
BENCHMARK(BM_QuickNoEffects)->Unit(benchmark::kSecond)->Iterations(2);
BENCHMARK(BM_QuickAllEffects8Coils)->Unit(benchmark::kSecond)->Iterations(1);
BENCHMARK(BM_Fig9NoEffects)->Unit(benchmark::kSecond)->Iterations(1);
BENCHMARK_MAIN();
