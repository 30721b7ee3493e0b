// Rasterisation and analytic-FT throughput. Run: build/release/bench/bench_phantoms
// Grids: the fig9 reconstruction grid (256×228×32 over 179×160×128 mm) and a 2×-in-plane fine grid
// (512×456×40, 9.3M voxels); ss = sub-samples per axis (ss³ per voxel).
#include <benchmark/benchmark.h>

#include <ctime>

#include "pmc/phantoms/phantom.hpp"

namespace pp = pmc::phantoms;

namespace {

// Google Benchmark's CPU column counts the main thread only; on a shared machine the process CPU
// of both raster threads is the fairer figure, so it is reported as a counter.
template <class F>
void run_timed(benchmark::State& state, F&& f) {
  const std::clock_t c0 = std::clock();
  for (auto _ : state) f();
  state.counters["cpu_s_all_threads"] =
      double(std::clock() - c0) / CLOCKS_PER_SEC /
      double(std::max<benchmark::IterationCount>(1, state.iterations()));
}

void BM_RasterPineapple(benchmark::State& state) {
  const pp::Phantom ph = pp::make_phantom("pineapple");
  const std::array<int, 3> n{int(state.range(0)), int(state.range(1)), int(state.range(2))};
  const Eigen::Vector3d fov(179.2, 159.6, 128.0);
  const pp::Grid3 g = pp::Grid3::centred(n, fov.cwiseQuotient(Eigen::Vector3d(n[0], n[1], n[2])));
  const auto pd = pp::tissue_property(ph, pp::TissueProperty::kPd);
  const int ss = int(state.range(3));
  run_timed(state, [&] { benchmark::DoNotOptimize(pp::rasterize(ph, g, pd, ss, true).data()); });
  state.counters["voxels"] = double(g.size());
  state.counters["voxels_per_s"] =
      benchmark::Counter(double(g.size()), benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_RasterPineapple)
    ->Args({256, 228, 32, 1})
    ->Args({256, 228, 32, 2})
    ->Args({256, 228, 32, 4})
    ->Args({512, 456, 40, 1})
    ->Args({512, 456, 40, 2})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MinTime(2.0);

// The engine's fig9 fine grid for a stationary scan (seqsim choose_fine_grid: h = 1/(2.2·k_max),
// ≤ 2 mm, phantom bounds + 6 mm), rasterised at the engine's default ss = 3.
void BM_RasterPineappleEngineGrid(benchmark::State& state) {
  const pp::Phantom ph = pp::make_phantom("pineapple");
  const pp::Grid3 g = pp::Grid3::centred({312, 187, 58}, Eigen::Vector3d(0.636, 0.636, 2.0),
                                         ph.bounds_mm().center());
  const auto pd = pp::tissue_property(ph, pp::TissueProperty::kPd);
  run_timed(state, [&] {
    benchmark::DoNotOptimize(pp::rasterize(ph, g, pd, int(state.range(0)), true).data());
  });
  state.counters["voxels"] = double(g.size());
}
BENCHMARK(BM_RasterPineappleEngineGrid)
    ->Arg(2)
    ->Arg(3)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_RasterLabels(benchmark::State& state) {
  const pp::Phantom ph = pp::make_phantom("pineapple");
  const pp::Grid3 g = pp::Grid3::centred({512, 456, 40}, Eigen::Vector3d(0.35, 0.35, 3.2));
  run_timed(state, [&] { benchmark::DoNotOptimize(pp::rasterize_labels(ph, g).data()); });
}
BENCHMARK(BM_RasterLabels)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_SheppLoganFourier(benchmark::State& state) {
  const pp::Phantom ph = pp::make_phantom("shepp-logan");
  const auto pd = pp::tissue_property(ph, pp::TissueProperty::kPd);
  Eigen::Vector3d k(0.01, -0.02, 0.005);
  for (auto _ : state) {
    benchmark::DoNotOptimize(ph.fourier(k, pd));
    k.x() += 1e-6;
  }
  state.SetItemsProcessed(state.iterations() * std::int64_t(ph.primitives.size()));
}
BENCHMARK(BM_SheppLoganFourier);

}  // namespace

BENCHMARK_MAIN();
