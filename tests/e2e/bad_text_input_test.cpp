// Corrupt motion CSVs, protocol TOMLs and NIfTI images given to every subcommand that reads them
// (scan --motion / --correction / --protocol, device --motion, register, compare): exit 2, one
// line on stderr naming the file, nothing under the output's final name.
#include <gtest/gtest.h>

#include <functional>
#include <limits>

#include "bad_files.hpp"
#include "bad_input_checks.hpp"
#include "e2e_util.hpp"
#include "pmc/recon/nifti.hpp"

namespace pmc::e2e {
namespace {

constexpr const char* kMotion =
    "# centre_mm=0,-30,0\n"
    "t_s,qw,qx,qy,qz,dx_mm,dy_mm,dz_mm\n"
    "0,1,0,0,0,0,0,0\n"
    "2,0.9961947,0.0871557,0,0,0,0,0\n"
    "4,0.9848078,0,0.1736482,0,0.5,0,0\n";

std::vector<BadFile> bad_motion_files() {
  auto v = generic_bad_files(kMotion);
  add_edits(
      v, kMotion,
      {
          {"header_renamed", "qw,qx", "qx,qw"},
          {"seven_columns", "2,0.9961947,0.0871557,0,0,0,0,0", "2,0.9961947,0.0871557,0,0,0,0"},
          {"not_a_number", "0.5,0,0", "half,0,0"},
          {"nan", "0.5,0,0", "nan,0,0"},
          {"infinite_time", "4,0.98", "inf,0.98"},
          {"quaternion_not_unit", "0.9961947", "0.8"},
          {"time_not_increasing", "4,0.98", "1,0.98"},
          {"centre_after_header", "# centre_mm=0,-30,0\nt_s,qw,qx,qy,qz,dx_mm,dy_mm,dz_mm\n",
           "t_s,qw,qx,qy,qz,dx_mm,dy_mm,dz_mm\n# centre_mm=0,-30,0\n"},
          {"centre_two_values", "centre_mm=0,-30,0", "centre_mm=0,-30"},
      });
  v.push_back({"header_only", BadFile::Kind::kBytes, "t_s,qw,qx,qy,qz,dx_mm,dy_mm,dz_mm\n"});
  return v;
}

constexpr const char* kProtocol =
    "name = \"tiny\"\n"
    "matrix = [16, 8, 4]\n"
    "voxel_mm = [4.0, 4.0, 8.0]\n"
    "readout_oversampling = 2\n"
    "tr_ms = 7.5\n"
    "te_ms = 3.76\n"
    "flip_deg = 8.0\n"
    "bandwidth_hz_per_pixel = 400.0\n"
    "line_order = \"phase_outer\"\n"
    "slab_mm = 128.0\n";

std::vector<BadFile> bad_protocol_files() {
  auto v = generic_bad_files(kProtocol);
  // An empty TOML is a valid all-defaults protocol; a directory has its own test below.
  v.erase(v.begin() + 1, v.begin() + 3);
  add_edits(v, kProtocol,
            {
                {"syntax_error", "tr_ms = 7.5", "tr_ms = = 7.5"},
                {"string_for_number", "tr_ms = 7.5", "tr_ms = \"fast\""},
                {"te_after_tr", "te_ms = 3.76", "te_ms = 12.0"},
                {"matrix_two_values", "[16, 8, 4]", "[16, 8]"},
                {"matrix_huge", "[16, 8, 4]", "[100000, 100000, 100000]"},
                {"matrix_negative", "[16, 8, 4]", "[16, -8, 4]"},
                {"voxel_zero", "[4.0, 4.0, 8.0]", "[4.0, 0.0, 8.0]"},
                {"voxel_nan", "[4.0, 4.0, 8.0]", "[4.0, nan, 8.0]"},
                {"unknown_line_order", "\"phase_outer\"", "\"spiral\""},
                {"unknown_preset", "name = \"tiny\"\n", "preset = \"fig99\"\n"},
                {"flip_negative", "flip_deg = 8.0", "flip_deg = -8.0"},
                {"unknown_start", "slab_mm = 128.0", "start = \"warm\""},
                {"dummy_trs_negative", "slab_mm = 128.0", "dummy_trs = -1"},
                {"slab_edge_too_wide", "slab_mm = 128.0", "slab_edge_mm = 128.0"},
            });
  return v;
}

// Runs `argv_for(input, output)` for every variant; `ext` is the input's suffix (readers pick
// the format by it).
void check_variants(const std::string& tag, const std::vector<BadFile>& variants,
                    const std::string& ext, const std::string& command, const std::string& out_ext,
                    const std::function<std::vector<std::string>(const std::string&,
                                                                 const std::string&)>& argv_for) {
  TempDir dir(tag);
  for (const auto& b : variants) {
    const std::string in = materialise(b, dir, "in_" + b.name + ext);
    const std::string out = out_ext.empty() ? "" : dir / ("out_" + b.name + out_ext);
    RunOptions o;
    o.timeout_s = 60;
    expect_bad_input(run(pmcsim(argv_for(in, out)), o), command, in, out, b.name);
  }
}

TEST(BadInput, ScanRejectsEveryCorruptMotionCsv) {
  ASSERT_GE(bad_motion_files().size(), 16u);
  check_variants("scan_motion", bad_motion_files(), ".csv", "scan", ".h5", [](auto& in, auto& out) {
    return std::vector<std::string>{"scan", "--motion", in, "--coils", "1", "-o", out};
  });
}

TEST(BadInput, ScanRejectsEveryCorruptCorrectionCsv) {
  check_variants("scan_corr", bad_motion_files(), ".csv", "scan", ".h5", [](auto& in, auto& out) {
    return std::vector<std::string>{"scan", "--correction", in, "--coils", "1", "-o", out};
  });
}

TEST(BadInput, DeviceRejectsEveryCorruptMotionCsv) {
  check_variants("device_motion", bad_motion_files(), ".csv", "device", ".bin",
                 [](auto& in, auto& out) {
                   return std::vector<std::string>{"device", "--motion", in, "--duration-s",
                                                   "1",      "--out",    out};
                 });
}

TEST(BadInput, ScanRejectsEveryCorruptProtocolToml) {
  ASSERT_GE(bad_protocol_files().size(), 16u);
  check_variants(
      "scan_protocol", bad_protocol_files(), ".toml", "scan", ".h5", [](auto& in, auto& out) {
        return std::vector<std::string>{"scan", "--protocol", in, "--coils", "1", "-o", out};
      });
}

// Bug 4 (docs/RELIABILITY.md, fixed): a directory named X.toml was read as an empty, all-defaults
// protocol and the scan ran.
TEST(BadInput, ScanRejectsADirectoryAsProtocol) {
  std::vector<BadFile> dir_only{{"directory", BadFile::Kind::kDirectory, ""}};
  check_variants("scan_protocol_dir", dir_only, ".toml", "scan", ".h5", [](auto& in, auto& out) {
    return std::vector<std::string>{"scan", "--protocol", in, "--coils", "1", "-o", out};
  });
}

// A small valid image written by the project's own writer, then damaged.
std::vector<BadFile> bad_nifti_files(const TempDir& dir) {
  recon::Image3 img;
  img.n = {12, 10, 8};
  img.spacing_mm = {2, 2, 3};
  img.data.assign(img.size(), 0.0f);
  for (std::size_t i = 0; i < img.data.size(); ++i) img.data[i] = float((i * 37) % 101);
  recon::write_nifti(img, dir / "valid.nii");
  const std::string valid = read_bytes(dir / "valid.nii");
  auto v = generic_bad_files(valid);
  auto patch = [&](const std::string& name, std::size_t offset, const std::string& bytes) {
    std::string s = valid;
    s.replace(offset, bytes.size(), bytes);
    v.push_back({name, BadFile::Kind::kBytes, s});
  };
  auto i16 = [](int16_t x) { return std::string(reinterpret_cast<const char*>(&x), 2); };
  patch("dim0_zero", 40, i16(0));
  patch("dim_negative", 42, i16(-12));
  patch("dims_lie_huge", 42, i16(30000) + i16(30000) + i16(30000));  // 2.7e13 voxels, few bytes
  patch("datatype_unsupported", 70, i16(2048));
  patch("vox_offset_below_header", 108, float_bytes(100.0f));
  patch("vox_offset_beyond_file", 108, float_bytes(1e8f));
  patch("magic_wrong", 344, std::string("n+2\0", 4));
  patch("sform_nan", 280, float_bytes(std::numeric_limits<float>::quiet_NaN()));
  return v;
}

TEST(BadInput, RegisterAndCompareRejectEveryCorruptNifti) {
  TempDir dir("nifti_src");
  const auto variants = bad_nifti_files(dir);
  ASSERT_GE(variants.size(), 16u);
  const std::string good = dir / "valid.nii";
  check_variants("register_fixed", variants, ".nii", "register", ".nii.gz",
                 [&](auto& in, auto& out) {
                   return std::vector<std::string>{"register", in, good, "-o", out};
                 });
  check_variants("register_moving", variants, ".nii", "register", ".nii.gz",
                 [&](auto& in, auto& out) {
                   return std::vector<std::string>{"register", good, in, "-o", out};
                 });
  check_variants("compare_a", variants, ".nii", "compare", ".nii.gz", [&](auto& in, auto& out) {
    return std::vector<std::string>{"compare", in, good, "--diff", out};
  });
  check_variants("compare_ref", variants, ".nii", "compare", ".nii.gz", [&](auto& in, auto& out) {
    return std::vector<std::string>{"compare", good, in, "--diff", out};
  });
}

}  // namespace
}  // namespace pmc::e2e
