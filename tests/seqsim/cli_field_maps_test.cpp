// `pmcsim phantom --maps` writes the off-resonance and receive fields the engine applies: its
// b0_chi_hz + b0_shim_hz and coil maps equal VoxelPhysics::terms on the same grid, at the identity
// pose, for the same B0 direction and the engine's centre frequency with the PD map as the weight.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <filesystem>
#include <thread>

#include "direct_util.hpp"
#include "pmc/core/limits.hpp"
#include "pmc/phantoms/phantom.hpp"
#include "pmc/phantoms/scanner.hpp"
#include "pmc/recon/nifti.hpp"
#include "pmc/seqsim/fine_object.hpp"
#include "test_util.hpp"

using namespace pmc;
using namespace pmc::seqsim;

TEST(CliFieldMaps, AreTheEnginesPerVoxelTerms) {
  const std::string dir = seqsim_test::scratch("field-maps-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const std::string prefix = dir + "/m";
  const Eigen::Vector3d b = Eigen::Vector3d(0.3, -0.5, 0.8).normalized();
  std::string err;
  ASSERT_EQ(seqsim_test::run_pmcsim("phantom --name ellipsoids --matrix 40,36,30 --voxel-mm 4,4,4 "
                                    "--supersample 2 --coils 2 --b0-axis 0.3,-0.5,0.8 --maps " +
                                        prefix + " -o " + dir + "/pd.nii.gz",
                                    &err),
            0)
      << err;
  const phantoms::Phantom ph = phantoms::make_phantom("ellipsoids");
  const auto scanner = phantoms::ScannerGeometry::defaults(2);
  FineObject obj;
  obj.grid = phantoms::Grid3::centred({40, 36, 30}, Eigen::Vector3d(4, 4, 4));
  obj.m0 = recon::read_nifti(dir + "/pd.nii.gz").data;
  const std::vector<int> labels = phantoms::rasterize_labels(ph, obj.grid);
  obj.label.assign(labels.begin(), labels.end());
  for (size_t v = 0; v < obj.m0.size(); ++v)
    if (obj.m0[v] != 0.0f) obj.active.push_back(std::uint32_t(v));
  // On as many threads as the command uses, so that FFTW plans the same transforms.
  obj.dipole_ppm = dipole_maps(
      ph, obj.grid, std::clamp(int(std::thread::hardware_concurrency()), 1, core::kMaxThreads));
  obj.df_ref_hz = mean_object_field_hz(obj, b, scanner.larmor_hz_per_ppm());
  Effects effects;
  effects.b0 = effects.coils = true;
  const VoxelPhysics physics(obj, ph, scanner, seqsim_test::tiny(), effects, 2,
                             Eigen::Vector3d::Zero(), 0.0, 2);
  PoseFrame f;  // the identity pose, B0 along b in the object frame
  f.b_object = b;
  const auto chi = recon::read_nifti(prefix + "_b0_chi_hz.nii.gz");
  const auto shim = recon::read_nifti(prefix + "_b0_shim_hz.nii.gz");
  double df_err = 0, coil_err = 0, df_peak = 0;
  VoxelTerms t;
  for (std::uint32_t v = 0; v < std::uint32_t(obj.grid.size()); ++v) {
    physics.terms(v, f, 0, 2, t);
    df_err =
        std::max(df_err, std::abs(double(chi.data[v]) + double(shim.data[v]) - double(t.df_hz)));
    df_peak = std::max(df_peak, std::abs(double(t.df_hz)));
  }
  for (int c = 0; c < 2; ++c) {
    const std::string coil = prefix + "_coil" + std::to_string(c);
    const auto mag = recon::read_nifti(coil + "_mag.nii.gz");
    const auto phase = recon::read_nifti(coil + "_phase.nii.gz");
    for (std::uint32_t v = 0; v < std::uint32_t(obj.grid.size()); ++v) {
      physics.terms(v, f, c, 1, t);
      coil_err =
          std::max(coil_err, double(std::abs(std::polar(mag.data[v], phase.data[v]) - t.coil[0])));
    }
  }
  std::printf(
      "field maps against the engine's terms: off-resonance max %.2e Hz (peak %.0f Hz), "
      "coils max %.2e\n",
      df_err, df_peak, coil_err);
  EXPECT_GT(df_peak, 100.0);
  // Float rounding only: the maps are floats, so their sum differs from the engine's float df by
  // an ulp or two at the peak (6.1e-5 Hz between 512 and 1024 Hz); the coil maps by the rounding of
  // magnitude and phase (the phase's ulp near π is 2.4e-7 rad, times |s| ≤ 0.3 here).
  EXPECT_LT(df_err, 2e-4);
  EXPECT_LT(coil_err, 1e-7);
  std::filesystem::remove_all(dir);
}
