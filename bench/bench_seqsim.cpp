// Engine throughput at the default accuracy (W = 7, σ = 2), in samples per second per coil.
#include <benchmark/benchmark.h>

#include "pmc/phantoms/phantom.hpp"
#include "pmc/seqsim/engine.hpp"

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

void BM_QuickNoEffects(benchmark::State& s) { run(s, "quick", "none", 1); }
void BM_QuickAllEffects8Coils(benchmark::State& s) { run(s, "quick", "all", 8); }
void BM_Fig9NoEffects(benchmark::State& s) { run(s, "fig9", "none", 1); }

}  // namespace

BENCHMARK(BM_QuickNoEffects)->Unit(benchmark::kSecond)->Iterations(2);
BENCHMARK(BM_QuickAllEffects8Coils)->Unit(benchmark::kSecond)->Iterations(1);
BENCHMARK(BM_Fig9NoEffects)->Unit(benchmark::kSecond)->Iterations(1);
BENCHMARK_MAIN();
