// fig9-size reconstruction (256x228x32 voxels, 512 samples a line, 8 coils) against
// `bart fft -i 7` on the same k-space written as BART .cfl/.hdr. Target: recon <= 1 s.
#include <benchmark/benchmark.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>

#include "pmc/recon/kspace.hpp"
#include "pmc/recon/nifti.hpp"
#include "pmc/recon/reconstruct.hpp"
#include "synthetic_raw.hpp"

namespace {

namespace fs = std::filesystem;

struct Fig9 {
  pmc::recon::KSpace ks;
  fs::path dir;
  Fig9() {
    const Eigen::Vector3d fov(256 * 0.7, 228 * 0.7, 32 * 4.0);
    ks = pmc::test::point_kspace(256, 228, 32, fov, {{{10.0, -20.0, 8.0}, {1.0, 0.0}}},
                                 std::vector<std::complex<double>>(8, {0.7, 0.3}));
    dir = fs::temp_directory_path() / ("pmc_bench_recon_" + std::to_string(::getpid()));
    fs::create_directories(dir);
    pmc::test::write_conventions_ismrmrd(ks, (dir / "raw.h5").string());
    write_cfl();
  }
  ~Fig9() {
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
  // BART: dims 512 x 228 x 32 x 8, column-major complex float (read fastest, then phase, ...).
  void write_cfl() const {
    std::ofstream hdr(dir / "ksp.hdr");
    hdr << "# Dimensions\n"
        << ks.nro << " " << ks.ny << " " << ks.nz << " " << ks.ncoils
        << " 1 1 1 1 1 1 1 1 1 1 1 1\n";
    std::vector<std::complex<float>> cfl(ks.data.size());
    const std::size_t nro = std::size_t(ks.nro), ny = std::size_t(ks.ny), nz = std::size_t(ks.nz);
    for (std::size_t l = 0; l < ks.lines.size(); ++l)
      for (int c = 0; c < ks.ncoils; ++c) {
        const std::size_t base = ((std::size_t(c) * nz + std::size_t(ks.lines[l].step2)) * ny +
                                  std::size_t(ks.lines[l].step1)) *
                                 nro;
        std::copy_n(ks.line_data(l, c), nro, cfl.begin() + std::ptrdiff_t(base));
      }
    std::ofstream out(dir / "ksp.cfl", std::ios::binary);
    out.write(reinterpret_cast<const char*>(cfl.data()),
              std::streamsize(cfl.size() * sizeof(cfl[0])));
  }
};

Fig9& fig9() {
  static Fig9 f;
  return f;
}

void BM_ReconSos_InMemory(benchmark::State& state) {
  auto& f = fig9();
  pmc::recon::reconstruct_sos(f.ks);  // plan created outside the timing (kept for the process)
  for (auto _ : state) benchmark::DoNotOptimize(pmc::recon::reconstruct_sos(f.ks).data.data());
}

void BM_ReconFileToFile(benchmark::State& state) {
  auto& f = fig9();
  const std::string raw = (f.dir / "raw.h5").string(), out = (f.dir / "img.nii.gz").string();
  pmc::recon::reconstruct_sos(f.ks);
  for (auto _ : state)
    pmc::recon::write_nifti(pmc::recon::reconstruct_sos(pmc::recon::read_ismrmrd(raw)), out);
}

void BM_ReadIsmrmrd(benchmark::State& state) {
  auto& f = fig9();
  const std::string raw = (f.dir / "raw.h5").string();
  for (auto _ : state) benchmark::DoNotOptimize(pmc::recon::read_ismrmrd(raw).data.data());
}

void BM_WriteNiftiGz(benchmark::State& state) {
  auto& f = fig9();
  const auto img = pmc::recon::reconstruct_sos(f.ks);
  const std::string out = (f.dir / "w.nii.gz").string();
  for (auto _ : state) pmc::recon::write_nifti(img, out);
}

// The same transform by BART, file to file as `bart` is used (0.14 s for one coil,
// docs/performance.md).
void run_bart(benchmark::State& state, const std::string& args) {
  auto& f = fig9();
  const std::string cmd = "cd " + f.dir.string() + " && bart " + args + " >/dev/null 2>&1";
  for (auto _ : state)
    if (std::system(cmd.c_str()) != 0) state.SkipWithError(("bart " + args + " failed").c_str());
}
void BM_BartFftInverse(benchmark::State& state) { run_bart(state, "fft -i 7 ksp img"); }
void BM_BartFftInverseRss(benchmark::State& state) {
  run_bart(state, "fft -i 7 ksp img && bart rss 8 img sos");
}

// With FFTW_MEASURE plans (planned once here, wisdom saved to ~/.cache/pmcsim for later runs).
void BM_ReconSos_MeasuredPlan(benchmark::State& state) {
  auto& f = fig9();
  const auto t0 = std::chrono::steady_clock::now();
  pmc::recon::measure_fft_plan(f.ks);
  state.counters["plan_s"] =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  for (auto _ : state) benchmark::DoNotOptimize(pmc::recon::reconstruct_sos(f.ks).data.data());
}

}  // namespace

BENCHMARK(BM_ReconSos_InMemory)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(5);
BENCHMARK(BM_BartFftInverse)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(5);
BENCHMARK(BM_BartFftInverseRss)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(5);
BENCHMARK(BM_ReadIsmrmrd)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);
BENCHMARK(BM_WriteNiftiGz)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);
BENCHMARK(BM_ReconFileToFile)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);
BENCHMARK(BM_ReconSos_MeasuredPlan)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(5);
BENCHMARK_MAIN();
