// Corrupt, truncated and inconsistent input files given to every pmcsim subcommand that reads
// them: exit 2, exactly one line on stderr naming the file, nothing under the output's final name
// (nor a .partial left behind). docs/RELIABILITY.md lists the cases.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "bad_files.hpp"
#include "bad_input_checks.hpp"
#include "e2e_util.hpp"
#include "synthetic_raw.hpp"

namespace pmc::e2e {
namespace {

constexpr float kMarker = 31337.25f;  // one sample value, found again in the file's bytes

recon::KSpace small_kspace() {
  auto ks =
      test::point_kspace(8, 4, 2, {64, 32, 16}, {{{3, -2, 1}, {5, 0}}}, {{1.0, 0.0}, {0.5, 0.25}});
  ks.data[17] = {kMarker, -kMarker};
  return ks;
}

// Writes a raw file whose header describes `header` and whose acquisitions are those of `ks`.
void write_raw(const recon::KSpace& ks, const recon::KSpace& header, const std::string& path,
               const std::string& xml_override = "") {
  std::filesystem::remove(path);
  ISMRMRD::Dataset d(path.c_str(), "/dataset", true);
  d.writeHeader(xml_override.empty() ? test::conventions_header_xml(header) : xml_override);
  ISMRMRD::Acquisition acq(std::uint16_t(ks.nro), std::uint16_t(ks.ncoils));
  for (std::size_t l = 0; l < ks.lines.size(); ++l) {
    acq.idx().kspace_encode_step_1 = std::uint16_t(ks.lines[l].step1);
    acq.idx().kspace_encode_step_2 = std::uint16_t(ks.lines[l].step2);
    acq.scan_counter() = std::uint32_t(l);
    std::copy(ks.line_data(l, 0), ks.line_data(l, 0) + std::size_t(ks.nro) * std::size_t(ks.ncoils),
              acq.getDataPtr());
    d.appendAcquisition(acq);
  }
}

std::vector<BadFile> bad_raw_files(const TempDir& dir) {
  const auto ks = small_kspace();
  write_raw(ks, ks, dir / "valid.h5");
  const std::string valid = read_bytes(dir / "valid.h5");
  auto v = generic_bad_files(valid);
  std::string nan = valid;
  const std::string marker = float_bytes(kMarker) + float_bytes(-kMarker);
  if (replace_once(nan, marker,
                   float_bytes(std::numeric_limits<float>::quiet_NaN()) + float_bytes(0.0f)))
    v.push_back({"nan_sample", BadFile::Kind::kBytes, nan});
  auto fewer = ks;
  fewer.nro = ks.nro / 2, fewer.nx = ks.nx / 2;
  write_raw(ks, fewer, dir / "x.h5");
  v.push_back({"header_sample_count_mismatch", BadFile::Kind::kBytes, read_bytes(dir / "x.h5")});
  auto shallow = ks;
  shallow.ny = 2;
  write_raw(ks, shallow, dir / "x.h5");
  v.push_back({"phase_counter_beyond_encoding", BadFile::Kind::kBytes, read_bytes(dir / "x.h5")});
  write_raw(ks, ks, dir / "x.h5", "<ismrmrdHeader><encoding><broken");
  v.push_back({"header_xml_broken", BadFile::Kind::kBytes, read_bytes(dir / "x.h5")});
  auto none = ks;
  none.lines.clear();
  write_raw(none, ks, dir / "x.h5");
  v.push_back({"no_acquisitions", BadFile::Kind::kBytes, read_bytes(dir / "x.h5")});
  std::filesystem::remove(dir / "x.h5");
  return v;
}

TEST(BadInput, ReconRejectsEveryCorruptRawFile) {
  TempDir dir("recon_bad");
  const auto variants = bad_raw_files(dir);
  ASSERT_GE(variants.size(), 13u);  // the marker was found, every variant was written
  for (const auto& b : variants) {
    const std::string in = materialise(b, dir, "raw_" + b.name + ".h5");
    const std::string out = dir / ("img_" + b.name + ".nii.gz");
    expect_bad_input(run(pmcsim({"recon", in, "-o", out})), "recon", in, out, b.name);
  }
}

// Every raw file found to crash libismrmrd or libhdf5 inside read_ismrmrd (docs/RELIABILITY.md,
// bug 1, fixed: the reader reads the header and acquisitions through its own checked HDF5 code),
// kept in fuzz/known-crashes/raw_h5/ and replayed here, also under ASan.
TEST(BadInput, ReconRejectsTheFuzzFoundRawFilesThatCrashIsmrmrd) {
  TempDir dir("recon_fuzz");
  const std::string root = std::string(PMC_SOURCE_DIR) + "/fuzz/known-crashes/raw_h5";
  int n = 0;
  for (const auto& e : std::filesystem::directory_iterator(root)) {
    const std::string out = dir / (e.path().stem().string() + ".nii.gz");
    expect_bad_input(run(pmcsim({"recon", e.path().string(), "-o", out})), "recon",
                     e.path().string(), out, e.path().filename().string());
    ++n;
  }
  EXPECT_GE(n, 3);
}

}  // namespace
}  // namespace pmc::e2e
