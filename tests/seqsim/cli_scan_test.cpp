// `pmcsim scan` contract: bad input → one line on stderr, exit 2, nothing under the final name.
#include <gtest/gtest.h>

#include <unistd.h>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "pmc/recon/kspace.hpp"
#include "pmc/seqsim/fft_table.hpp"
#include "test_util.hpp"

namespace {

void expect_bad(const std::string& args, const std::string& needle) {
  const std::string out = seqsim_test::scratch("bad-" + std::to_string(::getpid()) + ".h5");
  std::filesystem::remove(out);
  std::string err;
  const int rc = seqsim_test::run_pmcsim("scan " + args + " -o " + out, &err);
  EXPECT_EQ(rc, 2) << args << ": " << err;
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << args << ": " << err;
  EXPECT_NE(err.find(needle), std::string::npos) << args << ": " << err;
  EXPECT_FALSE(std::filesystem::exists(out)) << args;
  EXPECT_FALSE(std::filesystem::exists(out + ".partial")) << args;
}

std::string file_with(const std::string& name, const std::string& text) {
  const std::string path = seqsim_test::scratch(name);
  std::ofstream(path) << text;
  return path;
}

}  // namespace

TEST(CliScan, BadInputsExitTwoWithOneLine) {
  expect_bad("--protocol fig10", "fig10");
  expect_bad("--protocol " + file_with("te.toml", "te_ms = 1.5\n"), "te_ms=1.5");
  expect_bad("--protocol " + file_with("broken.toml", "tr_ms = [\n"), "malformed TOML");
  expect_bad("--protocol " + file_with("zero.toml", "matrix = [0, 8, 8]\n"), "matrix[0]");
  expect_bad("--phantom banana", "banana");
  expect_bad("--motion " +
                 file_with("nonunit.csv", "t_s,qw,qx,qy,qz,dx_mm,dy_mm,dz_mm\n0,2,0,0,0,0,0,0\n"),
             "nonunit.csv");
  expect_bad(
      "--motion " + file_with("nan.csv", "t_s,qw,qx,qy,qz,dx_mm,dy_mm,dz_mm\n0,nan,0,0,0,0,0,0\n"),
      "nan.csv");
  expect_bad("--motion no-such-scenario", "no-such-scenario");
  expect_bad("--correction sometimes", "sometimes");
  expect_bad("--effects coils,warp", "warp");
  expect_bad("--coils 0", "--coils");
  expect_bad("--snr nan", "--snr");
  expect_bad("--snr -3", "--snr");
  expect_bad("--seed x", "--seed");
  expect_bad("--noise-seed x", "--noise-seed=x is not an integer");
  expect_bad("--noise-seed -1", "--noise-seed=-1 must be >= 0");
  expect_bad("--noise-seed 1.5", "--noise-seed=1.5");
  expect_bad("--noise-seed 99999999999999999999", "--noise-seed=99999999999999999999");
  expect_bad("--bogus 1", "--bogus");
  expect_bad("--fft-table /nonexistent-dir/t.csv", "/nonexistent-dir/t.csv: cannot open");
  expect_bad("--node-reuse maybe", "--node-reuse=maybe must be on or off");
  expect_bad("--first-pose-frame yes", "--first-pose-frame=yes must be on or off");
  expect_bad("--dof 5", "--dof: '5' is not 3 (rotation) or 6");
  expect_bad("--dof 6 --correction none", "--dof 6: the correction 'none' gives rotations only");
  expect_bad("--fft-table " + file_with("seven.csv", "length,ns_per_point\n16,1\n21,0.5\n"),
             "seven.csv:3: length=21 must be a 2,3,5-smooth integer");
  expect_bad("--fft-table " + file_with("rate.csv", "length,ns_per_point\n16,fast\n"),
             "rate.csv:2: column ns_per_point value 'fast'");
  std::string err;
  EXPECT_EQ(seqsim_test::run_pmcsim("scan --effects none -o /nonexistent-dir/x.h5", &err), 2);
  EXPECT_NE(err.find("/nonexistent-dir/x.h5"), std::string::npos) << err;
}

TEST(CliScan, QuickScanWritesReadableRaw) {
  const std::string out = seqsim_test::scratch("quick.h5");
  std::filesystem::remove(out);
  std::string err;
  ASSERT_EQ(seqsim_test::run_pmcsim("scan --effects none --phantom sphere -o " + out, &err), 0)
      << err;
  ASSERT_TRUE(std::filesystem::exists(out));
  EXPECT_FALSE(std::filesystem::exists(out + ".partial"));
  const pmc::recon::KSpace ks = pmc::recon::read_ismrmrd(out);
  EXPECT_EQ(ks.nro, 160);
  EXPECT_EQ(int(ks.lines.size()), 1024);
  EXPECT_EQ(ks.ncoils, 1);
  const int rc = std::system(("ismrmrd_read_timing_test " + out + " >/dev/null 2>&1").c_str());
  EXPECT_EQ(WEXITSTATUS(rc), 0);
}

// --fft-table: the engine takes its oversampled lengths from the named table, and says so. The
// table makes the longest smooth length within 1.2× each target the cheapest (the rule takes the
// shortest even one).
TEST(CliScan, FftTableChoosesTheOversampledLengths) {
  auto smooth = [](int n) {
    for (int f : {2, 3, 5})
      while (n % f == 0) n /= f;
    return n == 1;
  };
  std::string table =
      "# lengths from 16 to 1024, the rate falling as length^-12\n"
      "length,ns_per_point\n";
  for (int n = 16; n <= 1024; ++n)
    if (smooth(n))
      table += std::to_string(n) + "," + std::to_string(std::pow(1000.0 / n, 12)) + "\n";
  const std::string path = file_with("falling.csv", table), out = seqsim_test::scratch("t.h5");
  std::string err;
  ASSERT_EQ(seqsim_test::run_pmcsim(
                "scan --effects none --phantom sphere --fft-table " + path + " -o " + out, &err),
            0)
      << err;
  EXPECT_NE(err.find(", lengths by fft table " + path + ")"), std::string::npos) << err;
  int fine[3] = {}, over[3] = {};
  const auto at = err.find("engine: fine grid ");
  ASSERT_NE(at, std::string::npos) << err;
  ASSERT_EQ(std::sscanf(err.c_str() + at, "engine: fine grid %dx%dx%d (oversampled %dx%dx%d",
                        &fine[0], &fine[1], &fine[2], &over[0], &over[1], &over[2]),
            6)
      << err;
  for (int a = 0; a < 3; ++a) {
    const int target = std::max(2 * fine[a], 14);
    int longest = target + target / 5;
    while (!smooth(longest)) --longest;
    EXPECT_EQ(over[a], longest) << a << ": fine " << fine[a];
    EXPECT_NE(over[a], pmc::seqsim::next_235_even(target)) << a;
  }
}
