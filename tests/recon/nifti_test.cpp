// NIfTI-1 I/O: geometry round trip, world -> voxel mapping, bad files, atomic writes, nibabel.
#include <gtest/gtest.h>
#include <zlib.h>

#include <Eigen/Geometry>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>

#include "pmc/core/error.hpp"
#include "pmc/recon/nifti.hpp"
#include "recon_test_util.hpp"

namespace fs = std::filesystem;
using pmc::recon::Image3;
using pmc::recon::read_nifti;
using pmc::recon::write_nifti;

namespace {

Image3 oblique_image() {
  Image3 img;
  img.n = {7, 5, 3};
  img.spacing_mm = {0.7, 0.9, 4.0};
  img.origin_mm = {-12.5, 30.25, -7.0};
  img.direction =
      Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 2, -0.5).normalized()).toRotationMatrix();
  img.data.resize(img.size());
  for (std::size_t i = 0; i < img.size(); ++i) img.data[i] = float(i) * 0.5f - 3.0f;
  return img;
}

void expect_same_geometry(const Image3& a, const Image3& b) {
  EXPECT_EQ(a.n, b.n);
  EXPECT_LT((a.spacing_mm - b.spacing_mm).norm(), 1e-5);
  EXPECT_LT((a.origin_mm - b.origin_mm).norm(), 1e-4);
  EXPECT_LT((a.direction - b.direction).norm(), 1e-5);
}

}  // namespace

TEST(Nifti, RoundTripGzAndPlain) {
  pmc::test::TempDir dir;
  const Image3 img = oblique_image();
  for (const char* name : {"a.nii.gz", "a.nii"}) {
    const std::string path = dir.file(name);
    write_nifti(img, path);
    EXPECT_FALSE(fs::exists(path + ".partial"));
    const Image3 back = read_nifti(path);
    expect_same_geometry(img, back);
    EXPECT_EQ(back.data, img.data) << name;
  }
  // .gz really is compressed (gzip magic), .nii is plain (NIfTI magic at 344).
  std::ifstream gz(dir.file("a.nii.gz"), std::ios::binary);
  unsigned char m[2];
  gz.read(reinterpret_cast<char*>(m), 2);
  EXPECT_EQ(m[0], 0x1f);
  EXPECT_EQ(m[1], 0x8b);
  std::ifstream plain(dir.file("a.nii"), std::ios::binary);
  char magic[4];
  plain.seekg(344);
  plain.read(magic, 4);
  EXPECT_STREQ(magic, "n+1");
}

TEST(Nifti, ReflectedDirectionKeepsSformAndQfac) {
  pmc::test::TempDir dir;
  Image3 img = oblique_image();
  img.direction.col(2) = -img.direction.col(2);  // det = -1: qform needs qfac = -1
  write_nifti(img, dir.file("r.nii"));
  expect_same_geometry(img, read_nifti(dir.file("r.nii")));
  // Force the reader onto the qform: zero sform_code in the file.
  std::fstream f(dir.file("r.nii"), std::ios::in | std::ios::out | std::ios::binary);
  const int16_t zero = 0;
  f.seekp(254);
  f.write(reinterpret_cast<const char*>(&zero), 2);
  f.close();
  expect_same_geometry(img, read_nifti(dir.file("r.nii")));
}

TEST(Nifti, WorldCoordinateMapsToExpectedVoxel) {
  // The conventions' reconstruction geometry: voxel N/2 at the isocentre, scanner axes.
  Image3 img;
  img.n = {8, 6, 4};
  img.spacing_mm = {0.7, 0.7, 4.0};
  img.origin_mm = {-4 * 0.7, -3 * 0.7, -2 * 4.0};
  img.data.assign(img.size(), 0.0f);
  img.at(5, 1, 3) = 1.0f;
  pmc::test::TempDir dir;
  write_nifti(img, dir.file("g.nii.gz"));
  const Image3 back = read_nifti(dir.file("g.nii.gz"));
  const Eigen::Vector3d iso = back.position_mm(4, 3, 2);
  EXPECT_LT(iso.norm(), 1e-6);
  // Inverse map a world point to a voxel index and find the marked voxel there.
  const Eigen::Vector3d x_mm(1 * 0.7, -2 * 0.7, 1 * 4.0);
  const Eigen::Vector3d ijk =
      (back.direction * back.spacing_mm.asDiagonal()).inverse() * (x_mm - back.origin_mm);
  EXPECT_LT((ijk - Eigen::Vector3d(5, 1, 3)).norm(), 1e-5);
  EXPECT_EQ(back.at(5, 1, 3), 1.0f);
}

TEST(Nifti, ReadsOtherDatatypesWithScaling) {
  pmc::test::TempDir dir;
  Image3 img;
  img.n = {3, 2, 1};
  img.data = {0, 1, 2, 3, 4, 5};
  write_nifti(img, dir.file("s.nii"));
  // Rewrite as int16 with slope 2, intercept -1.
  std::vector<char> bytes = pmc::test::read_bytes(dir.file("s.nii"));
  const int16_t type = 4, bitpix = 16;
  const float slope = 2.0f, inter = -1.0f;
  std::memcpy(&bytes[70], &type, 2);
  std::memcpy(&bytes[72], &bitpix, 2);
  std::memcpy(&bytes[112], &slope, 4);
  std::memcpy(&bytes[116], &inter, 4);
  bytes.resize(352);
  for (int16_t v : {int16_t(0), int16_t(1), int16_t(2), int16_t(-3), int16_t(4), int16_t(5)})
    bytes.insert(bytes.end(), reinterpret_cast<const char*>(&v),
                 reinterpret_cast<const char*>(&v) + 2);
  pmc::test::write_bytes(dir.file("s16.nii"), bytes);
  const Image3 back = read_nifti(dir.file("s16.nii"));
  EXPECT_EQ(back.data, (std::vector<float>{-1, 1, 3, -7, 7, 9}));
}

TEST(Nifti, BadFilesGiveOneLineErrorsNamingFileAndField) {
  pmc::test::TempDir dir;
  Image3 img;
  img.n = {4, 4, 4};
  img.data.assign(64, 1.0f);
  write_nifti(img, dir.file("ok.nii"));
  const std::vector<char> good = pmc::test::read_bytes(dir.file("ok.nii"));
  auto expect_error = [&](std::vector<char> bytes, const std::string& field) {
    const std::string path = dir.file("bad.nii");
    pmc::test::write_bytes(path, bytes);
    try {
      read_nifti(path);
      ADD_FAILURE() << "no error for " << field;
    } catch (const pmc::Error& e) {
      const std::string msg = e.what();
      EXPECT_EQ(e.kind(), pmc::ErrorKind::kBadInput);
      EXPECT_NE(msg.find(path), std::string::npos) << msg;
      EXPECT_NE(msg.find(field), std::string::npos) << msg;
      EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
    }
  };
  auto patched = [&](std::size_t off, const void* v, std::size_t n) {
    std::vector<char> b = good;
    std::memcpy(&b[off], v, n);
    return b;
  };
  expect_error(std::vector<char>(good.begin(), good.begin() + 100), "truncated");
  expect_error(std::vector<char>(good.begin(), good.end() - 10), "truncated");
  expect_error(patched(344, "xyz", 4), "magic");
  const int16_t neg = -4, big = 30000, cplx = 32;
  expect_error(patched(42, &neg, 2), "dim[1]");
  // 30000^2 * 4 voxels: absurd; must fail on the count, not try to allocate it.
  std::vector<char> huge = patched(42, &big, 2);
  std::memcpy(&huge[44], &big, 2);
  std::memcpy(&huge[46], &big, 2);
  expect_error(huge, "voxels");
  expect_error(patched(70, &cplx, 2), "datatype");
  expect_error(std::vector<char>(400, 'x'), "sizeof_hdr");
  EXPECT_THROW(read_nifti(dir.file("missing.nii")), pmc::Error);
}

TEST(Nifti, FailedWriteLeavesNoFile) {
  pmc::test::TempDir dir;
  Image3 img;
  img.n = {2, 2, 2};
  img.data.assign(8, 0.0f);
  const std::string path = dir.file("no/such/dir/x.nii.gz");
  try {
    write_nifti(img, path);
    FAIL() << "expected an error";
  } catch (const pmc::Error& e) {
    EXPECT_EQ(e.kind(), pmc::ErrorKind::kBadInput);  // the user chose an unwritable path
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos);
  }
  EXPECT_FALSE(fs::exists(path));
  img.data.resize(3);  // inconsistent image: rejected before any file appears
  EXPECT_THROW(write_nifti(img, dir.file("y.nii")), pmc::Error);
  EXPECT_FALSE(fs::exists(dir.file("y.nii")));
  EXPECT_FALSE(fs::exists(dir.file("y.nii.partial")));
}

TEST(Nifti, NibabelReadsTheSameAffine) {
  if (std::system("/usr/bin/python3 -c 'import nibabel' >/dev/null 2>&1") != 0)
    GTEST_SKIP() << "Debian python3-nibabel not installed";
  pmc::test::TempDir dir;
  const Image3 img = oblique_image();
  write_nifti(img, dir.file("nb.nii.gz"));
  const std::string out = dir.file("affine.txt");
  const std::string cmd = "/usr/bin/python3 -c \"import nibabel as nb, numpy as np; i = nb.load('" +
                          dir.file("nb.nii.gz") +
                          "'); a = i.affine; q = i.get_qform(); d = i.get_fdata(); "
                          "np.savetxt('" +
                          out +
                          "', np.vstack([a, q, [[d.shape[0], d.shape[1], d.shape[2], "
                          "d[3, 2, 1]]]]))\"";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  std::ifstream in(out);
  Eigen::Matrix4d expected = Eigen::Matrix4d::Identity();
  expected.topLeftCorner<3, 3>() = img.direction * img.spacing_mm.asDiagonal();
  expected.topRightCorner<3, 1>() = img.origin_mm;
  for (int m = 0; m < 2; ++m)  // sform affine, then qform affine
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) {
        double v = 0;
        in >> v;
        EXPECT_NEAR(v, expected(r, c), 1e-5) << "matrix " << m << " (" << r << "," << c << ")";
      }
  double nx = 0, ny = 0, nz = 0, v = 0;
  in >> nx >> ny >> nz >> v;
  EXPECT_EQ(nx, 7);
  EXPECT_EQ(ny, 5);
  EXPECT_EQ(nz, 3);
  EXPECT_FLOAT_EQ(float(v), img.at(3, 2, 1));
}

TEST(Nifti, ReadsBigEndianInt16WrittenByNibabel) {
  if (std::system("/usr/bin/python3 -c 'import nibabel' >/dev/null 2>&1") != 0)
    GTEST_SKIP() << "Debian python3-nibabel not installed";
  pmc::test::TempDir dir;
  const std::string path = dir.file("be.nii");
  // qform only (sform_code 0) so the reader's qform path is checked against nibabel's.
  const std::string cmd =
      "/usr/bin/python3 -c \"import nibabel as nb, numpy as np; "
      "d = (np.arange(24).reshape(4, 3, 2, order='F') - 5).astype('>i2'); "
      "a = np.array([[0, -2.0, 0, 10], [1.5, 0, 0, -20], [0, 0, 3.0, 5], [0, 0, 0, 1]]); "
      "h = nb.Nifti1Header(endianness='>'); i = nb.Nifti1Image(d, None, h); "
      "i.set_qform(a, 1); i.set_sform(None, 0); i.header.set_slope_inter(0.5, 1.0); "
      "nb.save(i, '" +
      path + "')\"";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  const Image3 img = read_nifti(path);
  EXPECT_EQ(img.n, (std::array<int, 3>{4, 3, 2}));
  EXPECT_LT((img.spacing_mm - Eigen::Vector3d(1.5, 2.0, 3.0)).norm(), 1e-5);
  Eigen::Matrix3d dir_expected;
  dir_expected << 0, -1, 0, 1, 0, 0, 0, 0, 1;
  EXPECT_LT((img.direction - dir_expected).norm(), 1e-5);
  EXPECT_LT((img.origin_mm - Eigen::Vector3d(10, -20, 5)).norm(), 1e-4);
  // Voxel (i, j, k) held i + 4 j + 12 k - 5, scaled by 0.5 and offset by 1.
  EXPECT_FLOAT_EQ(img.at(3, 2, 1), float((3 + 8 + 12 - 5) * 0.5 + 1.0));
  EXPECT_FLOAT_EQ(img.at(0, 0, 0), float(-5 * 0.5 + 1.0));
}
