// A full disk, simulated by RLIMIT_FSIZE in the child (SIGXFSZ ignored, so a write past the
// limit fails with EFBIG as it would with ENOSPC): pmcsim must exit 1 with one line naming the
// output, leave nothing under the final name (nor a .partial), and leave earlier outputs intact —
// including a previous file of the same name, since outputs are renamed into place only when whole.
#include <gtest/gtest.h>

#include <map>

#include "e2e_util.hpp"
#include "synthetic_raw.hpp"

namespace pmc::e2e {
namespace {

void expect_write_failure(const RunResult& r, const std::string& command, const std::string& what) {
  SCOPED_TRACE(what);
  EXPECT_EQ(r.signal, 0) << "killed by signal " << r.signal;
  EXPECT_EQ(r.exit_code, 1) << r.err;
  const auto err = lines(r.err);
  ASSERT_EQ(err.size(), 1u) << "stderr:\n" << r.err;
  EXPECT_EQ(err[0].rfind("pmcsim " + command + ": ", 0), 0u) << err[0];
}

std::map<std::string, std::string> files_in(const TempDir& dir) {
  std::map<std::string, std::string> m;
  for (const auto& name : dir.entries()) m[name] = read_bytes(dir / name);
  return m;
}

TEST(FullDisk, ReconFailsCleanlyAndKeepsThePreviousImage) {
  TempDir dir("recon_full");
  const auto ks =
      test::point_kspace(32, 16, 8, {128, 64, 32}, {{{3, -2, 1}, {5, 0}}, {{-20, 7, 4}, {2, 1}}},
                         {{1.0, 0.0}, {0.5, 0.25}});
  test::write_conventions_ismrmrd(ks, dir / "raw.h5");
  const std::string ref = dir / "img.nii.gz";
  ASSERT_EQ(run(pmcsim({"recon", dir / "raw.h5", "-o", ref})).exit_code, 0);
  const std::string before = read_bytes(ref);
  ASSERT_GT(before.size(), 1024u);
  RunOptions full;
  full.fsize_limit_bytes = before.size() / 2;

  const std::string fresh = dir / "new.nii.gz";
  expect_write_failure(run(pmcsim({"recon", dir / "raw.h5", "-o", fresh}), full), "recon",
                       "new name");
  EXPECT_FALSE(exists(fresh));
  EXPECT_FALSE(exists(fresh + ".partial"));

  expect_write_failure(run(pmcsim({"recon", dir / "raw.h5", "-o", ref}), full), "recon",
                       "same name");
  EXPECT_EQ(read_bytes(ref), before) << "the previous image was damaged";
  EXPECT_FALSE(exists(ref + ".partial"));
}

// The scan prints progress on stderr first; its last line must be the error, naming the output, and
// neither HDF5 nor ISMRMRD may print their own error stacks. (Was open bug 5: HDF5's exit-time
// cleanup segfaulted on the file whose close had failed; docs/RELIABILITY.md.)
TEST(FullDisk, ScanFailsCleanlyAndKeepsThePreviousRaw) {
  TempDir dir("scan_full");
  write_bytes(dir / "tiny.toml",
              "name = \"tiny\"\nmatrix = [16, 8, 4]\nvoxel_mm = [8.0, 8.0, 16.0]\ntr_ms = "
              "7.5\nte_ms = 3.76\n");
  auto scan = [&](const std::string& out) {
    return pmcsim({"scan", "--protocol", dir / "tiny.toml", "--coils", "2", "-o", out});
  };
  const std::string ref = dir / "raw.h5";
  const RunResult ok = run(scan(ref));
  ASSERT_EQ(ok.exit_code, 0) << ok.err;
  const std::string before = read_bytes(ref);
  ASSERT_GT(before.size(), 4096u);
  RunOptions full;
  full.fsize_limit_bytes = before.size() / 2;
  for (const std::string& out : {std::string(dir / "new.h5"), ref}) {
    SCOPED_TRACE(out);
    const RunResult r = run(scan(out), full);
    EXPECT_EQ(r.signal, 0);
    EXPECT_EQ(r.exit_code, 1) << r.err;
    const auto err = lines(r.err);
    ASSERT_FALSE(err.empty());
    EXPECT_EQ(err.back().rfind("pmcsim scan: ", 0), 0u) << err.back();
    EXPECT_NE(err.back().find(out), std::string::npos)
        << "the error does not name the output: " << err.back();
    EXPECT_NE(err.back().find("File too large"), std::string::npos)
        << "the error does not say why: " << err.back();
    for (const auto& l : err) {
      EXPECT_EQ(l.find("HDF5"), std::string::npos) << "HDF5's own error stack printed: " << l;
      EXPECT_EQ(l.rfind("ERROR", 0), std::string::npos) << "a library's own error printed: " << l;
    }
    EXPECT_FALSE(exists(out + ".partial"));
  }
  EXPECT_FALSE(exists(dir / "new.h5"));
  EXPECT_EQ(read_bytes(ref), before) << "the previous raw file was damaged";
}

// `phantom --maps` writes five images in turn: with the limit just below the largest, the run fails
// and every image it did leave is byte-identical to the unlimited run's (none truncated).
TEST(FullDisk, PhantomWithMapsLeavesOnlyWholeImages) {
  TempDir ok_dir("phantom_ok"), full_dir("phantom_full");
  const std::vector<std::string> args{"phantom",  "--name",     "pineapple", "--matrix",
                                      "48,32,32", "--voxel-mm", "4,5,5"};
  auto with_out = [&](const TempDir& d) {
    auto a = args;
    a.insert(a.end(), {"--maps", d / "map", "-o", d / "pd.nii.gz"});
    return pmcsim(a);
  };
  const RunResult ok = run(with_out(ok_dir));
  ASSERT_EQ(ok.exit_code, 0) << ok.err;
  const auto expected = files_in(ok_dir);
  ASSERT_GE(expected.size(), 2u);
  std::size_t largest = 0;
  for (const auto& [name, bytes] : expected) largest = std::max(largest, bytes.size());
  RunOptions full;
  full.fsize_limit_bytes = largest - 1;
  expect_write_failure(run(with_out(full_dir), full), "phantom", "maps");
  const auto left = files_in(full_dir);
  EXPECT_LT(left.size(), expected.size()) << "nothing failed: the limit was not reached";
  for (const auto& [name, bytes] : left) {
    ASSERT_TRUE(expected.count(name)) << "unexpected file " << name;
    EXPECT_EQ(bytes, expected.at(name)) << name << " is not whole";
  }
}

}  // namespace
}  // namespace pmc::e2e
