// `pmcsim phantom --maps`: the field maps (susceptibility and shim off-resonance, B1+, coil
// sensitivities) exist for every built-in phantom on the phantom's grid, --b0-axis is taken in the
// object frame, bad --b0-axis values exit 2 with one line, and nibabel opens the files.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>

#include "pmc/phantoms/phantom.hpp"
#include "pmc/recon/nifti.hpp"

namespace fs = std::filesystem;

namespace {

// Runs pmcsim with `args`; returns its exit status and, in *err, what it wrote to stderr.
int run(const std::string& args, std::string* err = nullptr) {
  const std::string cmd = std::string(PMCSIM_EXE) + " " + args + " 2>&1 >/dev/null";
  std::FILE* p = ::popen(cmd.c_str(), "r");
  if (p == nullptr) return -1;
  std::string text;
  char buf[512];
  while (std::fgets(buf, sizeof buf, p) != nullptr) text += buf;
  const int rc = ::pclose(p);
  if (err) *err = text;
  return WEXITSTATUS(rc);
}

// A scratch directory of its own, removed with everything in it at the end of the test.
struct Scratch {
  explicit Scratch(const std::string& tag)
      : path((fs::temp_directory_path() /
              ("pmc_cli_phantom_maps_" + tag + "_" + std::to_string(::getpid())))
                 .string()) {
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~Scratch() { fs::remove_all(path); }
  Scratch(const Scratch&) = delete;
  Scratch& operator=(const Scratch&) = delete;
  std::string path;
};

const char* const kFieldMaps[] = {"_b0_chi_hz", "_b0_shim_hz", "_b1"};

}  // namespace

TEST(CliPhantomMaps, FieldsOnThePhantomsGrid) {
  const Scratch scratch("fields");
  const std::string d = scratch.path, prefix = d + "/m";
  ASSERT_EQ(
      run("phantom --name sphere --matrix 40,36,32 --voxel-mm 4,4,5 --supersample 1 --coils 3 "
          "--maps " +
          prefix + " -o " + d + "/pd.nii.gz"),
      0);
  const auto pd = pmc::recon::read_nifti(d + "/pd.nii.gz");
  std::vector<std::string> files;
  for (const char* s : kFieldMaps) files.push_back(prefix + s + ".nii.gz");
  for (int c = 0; c < 3; ++c)
    for (const char* part : {"_mag", "_phase"})
      files.push_back(prefix + "_coil" + std::to_string(c) + part + ".nii.gz");
  EXPECT_FALSE(fs::exists(prefix + "_coil3_mag.nii.gz"));  // --coils 3: coils 0, 1, 2
  for (const auto& f : files) {
    ASSERT_TRUE(fs::exists(f)) << f;
    EXPECT_FALSE(fs::exists(f + ".partial")) << f;
    const auto img = pmc::recon::read_nifti(f);
    EXPECT_EQ(img.n, pd.n) << f;
    EXPECT_LT((img.spacing_mm - pd.spacing_mm).norm(), 1e-6) << f;
    EXPECT_LT((img.origin_mm - pd.origin_mm).norm(), 1e-4) << f;
    EXPECT_LT((img.direction - pd.direction).norm(), 1e-6) << f;
  }
  const int ci = 20, cj = 18, ck = 16;  // voxel N/2: the isocentre
  // The default scanner at the isocentre: B1+ scale 1, shim residual its 1.5 Hz offset.
  EXPECT_NEAR(pmc::recon::read_nifti(prefix + "_b1.nii.gz").at(ci, cj, ck), 1.0f, 1e-6f);
  EXPECT_NEAR(pmc::recon::read_nifti(prefix + "_b0_shim_hz.nii.gz").at(ci, cj, ck), 1.5f, 1e-5f);
  const auto mag = pmc::recon::read_nifti(prefix + "_coil0_mag.nii.gz");
  const auto phase = pmc::recon::read_nifti(prefix + "_coil0_phase.nii.gz");
  EXPECT_GT(*std::min_element(mag.data.begin(), mag.data.end()), 0.0f);
  EXPECT_LE(*std::max_element(phase.data.begin(), phase.data.end()), float(M_PI) + 1e-6f);
  EXPECT_GE(*std::min_element(phase.data.begin(), phase.data.end()), -float(M_PI) - 1e-6f);
  // Susceptibility field: uniform inside the sphere, where all of its PD-weighted mean sits, so
  // ≈ 0 Hz there; −800 Hz towards the poles along B0 (z) just outside, +400 Hz at the equator.
  const auto chi = pmc::recon::read_nifti(prefix + "_b0_chi_hz.nii.gz");
  EXPECT_NEAR(chi.at(ci, cj, ck), 0.0f, 5.0f);
  EXPECT_LT(chi.at(ci, cj, ck + 11), -500.0f);  // z = 55 mm
  EXPECT_GT(chi.at(ci + 14, cj, ck), 200.0f);   // x = 56 mm
}

TEST(CliPhantomMaps, B0AxisIsInTheObjectFrame) {
  // On a cubic grid the sphere's field for B0 along x is its field for B0 along z with the x and z
  // axes exchanged; the axis is normalised (5,0,0 = 1,0,0).
  const Scratch scratch("axis");
  const std::string d = scratch.path;
  const std::string common =
      "phantom --name sphere --matrix 32,32,32 --voxel-mm 5,5,5 "
      "--supersample 1 --coils 1 -o " +
      d + "/pd.nii.gz --maps ";
  ASSERT_EQ(run(common + d + "/z"), 0);  // the default: the scanner's B0, +Z at the identity pose
  ASSERT_EQ(run(common + d + "/x --b0-axis 5,0,0"), 0);
  const auto z = pmc::recon::read_nifti(d + "/z_b0_chi_hz.nii.gz");
  const auto x = pmc::recon::read_nifti(d + "/x_b0_chi_hz.nii.gz");
  double worst = 0, peak = 0;
  for (int k = 0; k < 32; ++k)
    for (int j = 0; j < 32; ++j)
      for (int i = 0; i < 32; ++i) {
        worst = std::max(worst, double(std::abs(x.at(i, j, k) - z.at(k, j, i))));
        peak = std::max(peak, double(std::abs(z.at(i, j, k))));
      }
  EXPECT_GT(peak, 500.0);
  EXPECT_LT(worst, 1e-3 * peak);
}

TEST(CliPhantomMaps, EveryBuiltInPhantomHasTheFieldMaps) {
  const Scratch scratch("all");
  const std::string d = scratch.path;
  for (const auto& name : pmc::phantoms::phantom_names()) {
    const std::string prefix = d + "/" + name;
    ASSERT_EQ(run("phantom --name " + name +
                  " --matrix 32,28,24 --voxel-mm 7,7,7 --supersample 1 --coils 2 --maps " + prefix +
                  " -o " + prefix + "_pd.nii"),
              0)
        << name;
    for (const char* s : kFieldMaps) {
      const auto img = pmc::recon::read_nifti(prefix + s + ".nii.gz");
      EXPECT_EQ(img.n, (std::array<int, 3>{32, 28, 24})) << name << s;
      EXPECT_TRUE(
          std::all_of(img.data.begin(), img.data.end(), [](float v) { return std::isfinite(v); }))
          << name << s;
    }
    for (const char* s : {"_coil0_mag", "_coil0_phase", "_coil1_mag", "_coil1_phase"})
      EXPECT_TRUE(fs::exists(prefix + s + ".nii.gz")) << name << s;
    const auto chi = pmc::recon::read_nifti(prefix + "_b0_chi_hz.nii.gz");
    EXPECT_GT(*std::max_element(chi.data.begin(), chi.data.end()) -
                  *std::min_element(chi.data.begin(), chi.data.end()),
              100.0f)
        << name;  // tissue against air: hundreds of Hz
  }
}

TEST(CliPhantomMaps, BadB0AxisExitsTwoWithOneLine) {
  const Scratch scratch("bad");
  const std::string d = scratch.path, prefix = d + "/bad";
  for (const char* axis :
       {"0,0,0", "1,2", "1,2,3,4", "1,nan,0", "inf,0,0", "a,b,c", "1,,2", "1,2,3,", "-0,0,0"}) {
    std::string err;
    EXPECT_EQ(run(std::string("phantom --name sphere --matrix 8,8,8 --maps ") + prefix +
                      " --b0-axis " + axis + " -o " + d + "/pd.nii.gz",
                  &err),
              2)
        << axis;
    EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << axis << ": " << err;
    EXPECT_NE(err.find("--b0-axis"), std::string::npos) << axis << ": " << err;
    EXPECT_NE(err.find(axis), std::string::npos) << axis << ": " << err;
  }
  std::string err;
  EXPECT_EQ(run("phantom --coils 0 --maps " + prefix + " -o " + d + "/pd.nii.gz", &err), 2);
  EXPECT_NE(err.find("--coils"), std::string::npos) << err;
  for (const char* without_maps : {"--b0-axis 1,0,0", "--coils 2"}) {
    EXPECT_EQ(run(std::string("phantom ") + without_maps + " -o " + d + "/pd.nii.gz", &err), 2);
    EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
    EXPECT_NE(err.find("--maps"), std::string::npos) << err;
  }
  EXPECT_TRUE(fs::is_empty(d)) << "bad input wrote files";
}

TEST(CliPhantomMaps, NibabelReadsTheFieldMaps) {
  if (std::system("/usr/bin/python3 -c 'import nibabel' >/dev/null 2>&1") != 0)
    GTEST_SKIP() << "Debian python3-nibabel not installed";
  const Scratch scratch("nibabel");
  const std::string d = scratch.path, prefix = d + "/m";
  ASSERT_EQ(run("phantom --name rod --matrix 12,20,16 --voxel-mm 3,3,3 --supersample 1 --coils 1 "
                "--maps " +
                prefix + " -o " + d + "/pd.nii.gz"),
            0);
  for (const char* s : {"_b0_chi_hz", "_b0_shim_hz", "_b1", "_coil0_mag", "_coil0_phase"}) {
    const std::string f = prefix + s + ".nii.gz";
    const auto img = pmc::recon::read_nifti(f);
    // nibabel's shape, world position of voxel (1, 2, 3) and value there.
    const std::string cmd =
        "/usr/bin/python3 -c \"import nibabel as nb, numpy as np; i = nb.load('" + f +
        "'); d = i.get_fdata(); w = i.affine @ [1, 2, 3, 1]; print(*d.shape, *w[:3], "
        "repr(float(d[1, 2, 3])))\"";
    std::FILE* p = ::popen(cmd.c_str(), "r");
    ASSERT_NE(p, nullptr);
    int nx = 0, ny = 0, nz = 0;
    double wx = 0, wy = 0, wz = 0, v = 0;
    const int got = std::fscanf(p, "%d %d %d %lf %lf %lf %lf", &nx, &ny, &nz, &wx, &wy, &wz, &v);
    ::pclose(p);
    ASSERT_EQ(got, 7) << f;
    EXPECT_EQ((std::array<int, 3>{nx, ny, nz}), img.n) << f;
    EXPECT_LT((Eigen::Vector3d(wx, wy, wz) - img.position_mm(1, 2, 3)).norm(), 1e-4) << f;
    EXPECT_DOUBLE_EQ(v, double(img.at(1, 2, 3))) << f;
  }
}
