// ISMRMRD reader and `pmcsim recon`: a synthetic file in the CONVENTIONS layout written with the
// reference library reads back identically and reconstructs to the expected image; bad files
// give one-line errors and exit 2.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "pmc/core/error.hpp"
#include "pmc/recon/kspace.hpp"
#include "pmc/recon/nifti.hpp"
#include "pmc/recon/reconstruct.hpp"
#include "recon_test_util.hpp"
#include "synthetic_raw.hpp"

namespace fs = std::filesystem;
using pmc::recon::KSpace;

namespace {

const Eigen::Vector3d kFov(16.0, 24.0, 32.0);  // 16x12x8, 1 x 2 x 4 mm
const Eigen::Matrix3d kDirs =
    Eigen::AngleAxisd(0.5, Eigen::Vector3d(1, 1, 0.2).normalized()).toRotationMatrix();
const Eigen::Vector3d kCentre(4.0, -6.0, 10.0);
const Eigen::Vector3d kPointLogical(3.0, -4.0, 8.0);  // voxel (8+3, 6-2, 4+2)

KSpace sample_kspace() {
  return pmc::test::point_kspace(16, 12, 8, kFov, {{kPointLogical, {1.0, 0.0}}},
                                 {{0.6, 0.8}, {0.0, -0.5}}, kDirs, kCentre);
}

struct RunResult {
  int code;
  std::string err;
};

RunResult run_pmcsim(const std::string& args, const pmc::test::TempDir& dir) {
  const std::string err = dir.file("stderr.txt");
  const std::string cmd = std::string(PMCSIM_EXE) + " " + args + " >/dev/null 2>" + err;
  const int rc = std::system(cmd.c_str());
  return {WEXITSTATUS(rc), pmc::test::read_text(err)};
}

void expect_one_line_error(const RunResult& r, const std::string& needle) {
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find(needle), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
}

}  // namespace

TEST(Ismrmrd, SyntheticFileReadsBackIdentically) {
  pmc::test::TempDir dir;
  const KSpace ks = sample_kspace();
  pmc::test::write_conventions_ismrmrd(ks, dir.file("raw.h5"));
  const KSpace back = pmc::recon::read_ismrmrd(dir.file("raw.h5"));
  EXPECT_EQ(back.nro, 32);
  EXPECT_EQ(back.nx, 16);
  EXPECT_EQ(back.ny, 12);
  EXPECT_EQ(back.nz, 8);
  EXPECT_EQ(back.ncoils, 2);
  EXPECT_LT((back.fov_mm - kFov).norm(), 1e-6);
  EXPECT_NEAR(back.tr_ms, 7.5, 1e-6);
  EXPECT_NEAR(back.te_ms, 3.76, 1e-6);
  EXPECT_NEAR(back.flip_angle_deg, 15, 1e-6);
  EXPECT_NEAR(back.dwell_us, ks.dwell_us, 1e-4);
  ASSERT_EQ(back.lines.size(), ks.lines.size());
  EXPECT_EQ(back.data, ks.data);  // samples are float in both: bit-identical
  for (std::size_t l = 0; l < ks.lines.size(); ++l) {
    const auto &a = ks.lines[l], &b = back.lines[l];
    EXPECT_EQ(a.step1, b.step1);
    EXPECT_EQ(a.step2, b.step2);
    EXPECT_EQ(a.scan_counter, b.scan_counter);
    EXPECT_EQ(a.time_stamp_ticks, b.time_stamp_ticks);
    EXPECT_NEAR(a.echo_time_s, b.echo_time_s, 1e-6);
    EXPECT_LT((a.read_dir_s - b.read_dir_s).norm(), 1e-6);  // LPS in the file, S here
    EXPECT_LT((a.phase_dir_s - b.phase_dir_s).norm(), 1e-6);
    EXPECT_LT((a.slice_dir_s - b.slice_dir_s).norm(), 1e-6);
    EXPECT_LT((a.position_mm_s - b.position_mm_s).norm(), 1e-5);
  }
}

TEST(Ismrmrd, FileIsStoredInLps) {
  // The point of the boundary: the file's read_dir is the LPS form of the scanner-frame column.
  pmc::test::TempDir dir;
  pmc::test::write_conventions_ismrmrd(sample_kspace(), dir.file("raw.h5"));
  ISMRMRD::Dataset d(dir.file("raw.h5").c_str(), "/dataset", false);
  ISMRMRD::Acquisition acq;
  d.readAcquisition(0, acq);
  EXPECT_NEAR(acq.read_dir()[0], -kDirs(0, 0), 1e-6);
  EXPECT_NEAR(acq.read_dir()[1], -kDirs(1, 0), 1e-6);
  EXPECT_NEAR(acq.read_dir()[2], kDirs(2, 0), 1e-6);
  EXPECT_NEAR(acq.position()[0], -kCentre.x(), 1e-6);
}

TEST(Ismrmrd, CliReconstructsSyntheticFileToExpectedNifti) {
  pmc::test::TempDir dir;
  pmc::test::write_conventions_ismrmrd(sample_kspace(), dir.file("raw.h5"));
  const RunResult r = run_pmcsim("recon " + dir.file("raw.h5") + " -o " + dir.file("img.nii.gz") +
                                     " --png " + dir.file("m.png"),
                                 dir);
  ASSERT_EQ(r.code, 0) << r.err;
  ASSERT_TRUE(fs::exists(dir.file("m.png")));
  const pmc::recon::Image3 img = pmc::recon::read_nifti(dir.file("img.nii.gz"));
  EXPECT_EQ(img.n, (std::array<int, 3>{16, 12, 8}));
  EXPECT_LT((img.spacing_mm - Eigen::Vector3d(1, 2, 4)).norm(), 1e-6);
  EXPECT_LT((img.direction - kDirs).norm(), 1e-5);
  // The peak is where the point is, in scanner mm, with value rss(sensitivities) / voxel volume.
  std::size_t peak = 0;
  for (std::size_t v = 0; v < img.data.size(); ++v)
    if (img.data[v] > img.data[peak]) peak = v;
  EXPECT_EQ(peak, img.index(11, 4, 6));
  EXPECT_NEAR(img.data[peak], std::sqrt(1.0 + 0.25) / 8.0, 1e-5);
  EXPECT_LT((img.position_mm(11, 4, 6) - (kCentre + kDirs * kPointLogical)).norm(), 1e-4);
}

TEST(Ismrmrd, CounterOutsideEncodingLimitsIsNamed) {
  pmc::test::TempDir dir;
  KSpace ks = sample_kspace();
  ks.lines[17].step1 = 12;  // ny = 12: valid 0..11
  pmc::test::write_conventions_ismrmrd(ks, dir.file("bad.h5"));
  try {
    pmc::recon::read_ismrmrd(dir.file("bad.h5"));
    FAIL() << "expected an error";
  } catch (const pmc::Error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find(dir.file("bad.h5")), std::string::npos) << m;
    EXPECT_NE(m.find("acquisition 17"), std::string::npos) << m;
    EXPECT_NE(m.find("kspace_encode_step_1=12"), std::string::npos) << m;
  }
  expect_one_line_error(
      run_pmcsim("recon " + dir.file("bad.h5") + " -o " + dir.file("x.nii.gz"), dir),
      "kspace_encode_step_1");
  EXPECT_FALSE(fs::exists(dir.file("x.nii.gz")));
}

TEST(Ismrmrd, MissingGarbageAndTruncatedFilesExitTwoWithOneLine) {
  pmc::test::TempDir dir;
  expect_one_line_error(
      run_pmcsim("recon " + dir.file("nope.h5") + " -o " + dir.file("a.nii.gz"), dir),
      "no such file");
  pmc::test::write_bytes(dir.file("garbage.h5"), std::vector<char>(4096, 'g'));
  expect_one_line_error(
      run_pmcsim("recon " + dir.file("garbage.h5") + " -o " + dir.file("a.nii.gz"), dir),
      "garbage.h5");
  pmc::test::write_conventions_ismrmrd(sample_kspace(), dir.file("full.h5"));
  std::vector<char> bytes = pmc::test::read_bytes(dir.file("full.h5"));
  bytes.resize(bytes.size() / 2);
  pmc::test::write_bytes(dir.file("trunc.h5"), bytes);
  expect_one_line_error(
      run_pmcsim("recon " + dir.file("trunc.h5") + " -o " + dir.file("a.nii.gz"), dir), "trunc.h5");
  EXPECT_FALSE(fs::exists(dir.file("a.nii.gz")));
  EXPECT_THROW(pmc::recon::read_ismrmrd(dir.file("trunc.h5")), pmc::Error);
}

TEST(Ismrmrd, BadUsageExitsTwo) {
  pmc::test::TempDir dir;
  EXPECT_EQ(run_pmcsim("recon", dir).code, 2);
  EXPECT_EQ(run_pmcsim("recon a.h5 b.h5", dir).code, 2);
  EXPECT_EQ(run_pmcsim("recon --help", dir).code, 0);
}

TEST(Ismrmrd, UnwritableOutputExitsTwoAndLeavesNoFile) {
  pmc::test::TempDir dir;
  pmc::test::write_conventions_ismrmrd(sample_kspace(), dir.file("raw.h5"));
  const RunResult r =
      run_pmcsim("recon " + dir.file("raw.h5") + " -o " + dir.file("no/dir/img.nii.gz"), dir);
  expect_one_line_error(r, "no/dir/img.nii.gz");
  EXPECT_FALSE(fs::exists(dir.file("no/dir/img.nii.gz")));
}
