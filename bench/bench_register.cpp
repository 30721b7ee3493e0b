// Rigid registration of one fig9-size pair (256x228x32, 0.7x0.7x4 mm): the pineapple rasterised
// analytically at the reference pose and at a known oblique rotation + translation. Times pmc's
// ITK v4 registration (defaults and variants) and Debian elastix (Euler, Mattes MI, adaptive SGD)
// on the same NIfTI pair, in one run; counters: seconds (wall), cpu_s, angle_err_deg (angle of
// R_regᵀ·R_true), axis_err_deg, t_err_mm, iterations. Run: build/release/bench/bench_register.
#include <benchmark/benchmark.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <regex>
#include <sstream>

#include <sys/resource.h>
#include <unistd.h>

#include <Eigen/Geometry>

#include "pmc/phantoms/phantom.hpp"
#include "pmc/recon/nifti.hpp"
#include "pmc/recon/register.hpp"

namespace {

namespace fs = std::filesystem;
using pmc::recon::Image3;
using pmc::recon::RigidPose;

fs::path g_pair_dir;  // removed at exit

struct Pair {
  Image3 fixed, moving;
  RigidPose truth;
  fs::path dir;
};

Image3 render(const pmc::phantoms::Phantom& p, const pmc::phantoms::Grid3& g,
              const RigidPose& pose) {
  // Object-frame position of scanner voxel x: Rᵀ(x − t) — the grid itself is moved, no resampling.
  pmc::phantoms::Grid3 object_grid = g;
  object_grid.origin_mm = pose.R_scanner.transpose() * (g.origin_mm - pose.t_scanner_mm);
  object_grid.direction = pose.R_scanner.transpose() * g.direction;
  Image3 img;
  img.n = g.n;
  img.spacing_mm = g.spacing_mm;
  img.origin_mm = g.origin_mm;
  img.direction = g.direction;
  img.data = pmc::phantoms::rasterize(
      p, object_grid, pmc::phantoms::tissue_property(p, pmc::phantoms::TissueProperty::kPd), 3);
  return img;
}

const Pair& pair() {
  static const Pair pr = [] {
    Pair out;
    const auto p = pmc::phantoms::make_phantom("pineapple");
    const auto g = pmc::phantoms::Grid3::centred({256, 228, 32}, {0.7, 0.7, 4.0});
    const Eigen::Vector3d axis = Eigen::Vector3d(0.35, -0.55, 0.76).normalized();
    out.truth = {Eigen::AngleAxisd(14.96 * std::numbers::pi / 180, axis).toRotationMatrix(),
                 {1.8, -2.4, 1.1}};
    out.fixed = render(p, g, RigidPose{});
    out.moving = render(p, g, out.truth);
    out.dir = fs::temp_directory_path() / ("pmc_bench_register_" + std::to_string(::getpid()));
    fs::create_directories(out.dir);
    g_pair_dir = out.dir;
    pmc::recon::write_nifti(out.fixed, (out.dir / "fixed.nii.gz").string());
    pmc::recon::write_nifti(out.moving, (out.dir / "moving.nii.gz").string());
    return out;
  }();
  return pr;
}

// CPU seconds of this process (who = RUSAGE_SELF) or of its finished children (elastix): on a
// shared machine the wall time depends on the load, the CPU time much less.
double cpu_seconds(int who) {
  rusage u{};
  getrusage(who, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

void report(benchmark::State& state, const RigidPose& reg, double seconds) {
  const auto& t = pair().truth;
  const auto err = pmc::recon::axis_angle_of(reg.R_scanner.transpose() * t.R_scanner);
  const auto a_reg = pmc::recon::axis_angle_of(reg.R_scanner),
             a_true = pmc::recon::axis_angle_of(t.R_scanner);
  state.counters["seconds"] = seconds;
  state.counters["angle_err_deg"] = err.angle_deg;
  state.counters["angle_deg"] = a_reg.angle_deg;
  state.counters["axis_err_deg"] =
      std::atan2(a_reg.axis.cross(a_true.axis).norm(), a_reg.axis.dot(a_true.axis)) * 180 /
      std::numbers::pi;
  state.counters["t_err_mm"] = (reg.t_scanner_mm - t.t_scanner_mm).norm();
  double load[1] = {0};
  if (getloadavg(load, 1) == 1) state.counters["load1"] = load[0];  // the machine is shared
}

void run_pmc(benchmark::State& state, pmc::recon::RegistrationSettings s) {
  const Pair& pr = pair();
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    const double cpu0 = cpu_seconds(RUSAGE_SELF);
    const auto r = pmc::recon::register_images(pr.fixed, pr.moving, s);
    const double sec = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    state.counters["cpu_s"] = cpu_seconds(RUSAGE_SELF) - cpu0;
    state.counters["iterations"] = r.iterations;
    report(state, r.pose, sec);
  }
}

using pmc::recon::RegistrationSettings;

// The defaults: mean squares, object region, every 2nd in-plane voxel on the full-resolution level,
// per-level first/min steps (coarse levels do the work, the finest polishes).
void BM_PmcRigidDefault(benchmark::State& state) { run_pmc(state, {}); }

void BM_PmcRigidFullSampling(benchmark::State& state) {  // every object voxel at full resolution
  RegistrationSettings s;
  s.sampling = pmc::recon::RegistrationSampling::kFull;
  run_pmc(state, s);
}

void BM_PmcRigidWholeImage(benchmark::State& state) {  // no object region, every voxel
  RegistrationSettings s;
  s.sampling = pmc::recon::RegistrationSampling::kFull;
  s.region = pmc::recon::RegistrationRegion::kWholeImage;
  run_pmc(state, s);
}

// The earlier, uniform schedule on the current pyramid: every level starts at 1 mm and polishes to
// 5 µm, every voxel of the whole image (what the per-level steps and the object region save).
void BM_PmcRigidUniformSchedule(benchmark::State& state) {
  RegistrationSettings s;
  s.sampling = pmc::recon::RegistrationSampling::kFull;
  s.region = pmc::recon::RegistrationRegion::kWholeImage;
  s.first_step_mm = {1.0, 1.0, 1.0};
  s.min_step_mm = {0.005, 0.005, 0.005};
  run_pmc(state, s);
}

void BM_PmcRigidTwoCoarseLevels(benchmark::State& state) {  // no full-resolution level at all
  RegistrationSettings s;
  s.shrink_factors = {4, 2};
  s.smoothing_sigmas_voxels = {2.0, 1.0};
  s.first_step_mm = {1.0, 0.3};
  s.min_step_mm = {0.02, 0.005};
  run_pmc(state, s);
}

void BM_PmcRigidMattes(benchmark::State& state) {
  RegistrationSettings s;
  s.metric = pmc::recon::RegistrationMetric::kMattesMutualInformation;
  run_pmc(state, s);
}

// What reproduce uses for Table I: both images divided by their masked local mean first
// (docs/registration.md).
void BM_PmcRigidFlatten(benchmark::State& state) {
  RegistrationSettings s;
  s.intensity = pmc::recon::RegistrationIntensity::kFlatten;
  run_pmc(state, s);
}

void BM_PmcRigidOneThread(benchmark::State& state) {
  RegistrationSettings s;
  s.threads = 1;
  run_pmc(state, s);
}

constexpr const char* kElastixParams[] = {
    "(FixedInternalImagePixelType \"float\")",
    "(MovingInternalImagePixelType \"float\")",
    "(FixedImageDimension 3)",
    "(MovingImageDimension 3)",
    "(UseDirectionCosines \"true\")",
    "(Registration \"MultiResolutionRegistration\")",
    "(Interpolator \"BSplineInterpolator\")",
    "(ResampleInterpolator \"FinalBSplineInterpolator\")",
    "(Resampler \"DefaultResampler\")",
    "(FixedImagePyramid \"FixedSmoothingImagePyramid\")",
    "(MovingImagePyramid \"MovingSmoothingImagePyramid\")",
    "(Optimizer \"AdaptiveStochasticGradientDescent\")",
    "(Transform \"EulerTransform\")",
    "(Metric \"AdvancedMattesMutualInformation\")",
    "(NumberOfHistogramBins 32)",
    "(AutomaticScalesEstimation \"true\")",
    "(AutomaticTransformInitialization \"true\")",
    "(AutomaticTransformInitializationMethod \"CenterOfGravity\")",
    "(HowToCombineTransforms \"Compose\")",
    "(NumberOfResolutions 3)",
    "(MaximumNumberOfIterations 2000)",
    "(ImageSampler \"RandomCoordinate\")",
    "(NumberOfSpatialSamples 4096)",
    "(NewSamplesEveryIteration \"true\")",
    "(BSplineInterpolationOrder 1)",
    "(FinalBSplineInterpolationOrder 3)",
    "(DefaultPixelValue 0)",
    "(WriteResultImage \"false\")",
    "(ResultImageFormat \"nii\")"};

std::vector<double> numbers_of(const std::string& text, const std::string& key) {
  const std::regex re("\\(" + key + " ([^)]*)\\)");
  std::smatch m;
  if (!std::regex_search(text, m, re)) return {};
  std::istringstream in(m[1].str());
  std::vector<double> v;
  for (double x; in >> x;) v.push_back(x);
  return v;
}

// elastix's Euler transform (LPS): T(p) = Rz·Rx·Ry·(p − c) + c + t, fixed → moving like ITK's.
RigidPose elastix_pose(const fs::path& transform_file) {
  std::ifstream in(transform_file);
  std::stringstream buffer;
  buffer << in.rdbuf();
  const std::string text = buffer.str();
  const auto p = numbers_of(text, "TransformParameters"),
             c = numbers_of(text, "CenterOfRotationPoint");
  if (p.size() != 6 || c.size() != 3) return {};
  const Eigen::Matrix3d R = (Eigen::AngleAxisd(p[2], Eigen::Vector3d::UnitZ()) *
                             Eigen::AngleAxisd(p[0], Eigen::Vector3d::UnitX()) *
                             Eigen::AngleAxisd(p[1], Eigen::Vector3d::UnitY()))
                                .toRotationMatrix();
  const Eigen::Vector3d centre(c[0], c[1], c[2]), t(p[3], p[4], p[5]);
  const Eigen::Matrix3d P = pmc::recon::lps_from_scanner_matrix();
  return {P * R * P, pmc::recon::scanner_from_lps(centre - R * centre + t)};
}

void BM_ElastixRigid(benchmark::State& state) {
  const Pair& pr = pair();
  const fs::path out = pr.dir / "elastix";
  fs::create_directories(out);
  {
    std::ofstream params(pr.dir / "rigid.txt");
    for (const char* line : kElastixParams) params << line << "\n";
  }
  const std::string cmd = "elastix -f " + (pr.dir / "fixed.nii.gz").string() + " -m " +
                          (pr.dir / "moving.nii.gz").string() + " -p " +
                          (pr.dir / "rigid.txt").string() + " -out " + out.string() +
                          " -threads 2 > " + (pr.dir / "elastix.log").string() + " 2>&1";
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    const double cpu0 = cpu_seconds(RUSAGE_CHILDREN);
    const int rc = std::system(cmd.c_str());
    state.counters["cpu_s"] = cpu_seconds(RUSAGE_CHILDREN) - cpu0;
    const double sec = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (rc != 0) {
      state.SkipWithError(("elastix failed; see " + (pr.dir / "elastix.log").string()).c_str());
      break;
    }
    report(state, elastix_pose(out / "TransformParameters.0.txt"), sec);
  }
}

#define PMC_ONCE(f) BENCHMARK(f)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime()
PMC_ONCE(BM_PmcRigidDefault);
PMC_ONCE(BM_PmcRigidFullSampling);
PMC_ONCE(BM_PmcRigidWholeImage);
PMC_ONCE(BM_PmcRigidUniformSchedule);
PMC_ONCE(BM_PmcRigidTwoCoarseLevels);
PMC_ONCE(BM_PmcRigidMattes);
PMC_ONCE(BM_PmcRigidFlatten);
PMC_ONCE(BM_PmcRigidOneThread);
PMC_ONCE(BM_ElastixRigid);

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  std::error_code ec;
  if (!g_pair_dir.empty()) fs::remove_all(g_pair_dir, ec);  // the NIfTI pair and elastix's output
  return 0;
}
