// End-to-end checks of the pmcsim binary's command-line contract.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "pmc/core/limits.hpp"

namespace {
int run(const std::string& args) {
  std::string cmd = std::string(PMCSIM_EXE) + " " + args + " >/dev/null 2>&1";
  int rc = std::system(cmd.c_str());
  return WEXITSTATUS(rc);
}
}  // namespace

TEST(Cli, HelpExitsZero) { EXPECT_EQ(run("--help"), 0); }
TEST(Cli, UnknownCommandExitsTwo) { EXPECT_EQ(run("no-such-command"), 2); }
TEST(Cli, UnknownOptionExitsTwo) { EXPECT_EQ(run("version --bogus 1"), 2); }
TEST(Cli, SubcommandHelpExitsZero) { EXPECT_EQ(run("version --help"), 0); }

// The closed-loop and reproduce options: one line on stderr, exit 2, nothing under the final name.
namespace {
struct BadRun {
  int rc;
  std::string err;
};
BadRun run_capture(const std::string& args) {
  // One file per test: ctest -j runs these tests at the same time, and a shared file mixed their
  // stderr.
  const std::string err = std::string(PMC_BINARY_DIR) + "/cli_test_err_" +
                          ::testing::UnitTest::GetInstance()->current_test_info()->name() + ".txt";
  const int rc =
      std::system((std::string(PMCSIM_EXE) + " " + args + " >/dev/null 2>" + err).c_str());
  std::FILE* f = std::fopen(err.c_str(), "r");
  std::string text;
  for (int c; f && (c = std::fgetc(f)) != EOF;) text.push_back(char(c));
  if (f) std::fclose(f);
  return {WEXITSTATUS(rc), text};
}
void expect_one_line_exit_two(const std::string& args, const std::string& needle,
                              const std::string& out) {
  std::remove(out.c_str());
  const BadRun r = run_capture(args);
  EXPECT_EQ(r.rc, 2) << args;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_NE(r.err.find(needle), std::string::npos) << r.err;
  EXPECT_EQ(std::fopen(out.c_str(), "r"), nullptr) << out;
}
}  // namespace

TEST(Cli, ScanClosedLoopBadOptions) {
  const std::string out = std::string(PMC_BINARY_DIR) + "/cli_bad_scan.h5";
  const std::string base = "scan --effects none -o " + out + " --correction tracker ";
  expect_one_line_exit_two(base + "--clock sundial", "--clock=sundial", out);
  expect_one_line_exit_two(base + "--miss-policy pray", "--miss-policy=pray", out);
  expect_one_line_exit_two(base + "--query-offset-ms 9", "--query-offset-ms", out);
  expect_one_line_exit_two(base + "--clock realtime", "--tracker", out);
  expect_one_line_exit_two(base + "--imperfections some", "some", out);
  expect_one_line_exit_two("scan --effects none -o " + out + " --clock realtime",
                           "--correction tracker", out);
  // The tracker kinds (docs/trackers.md) and the degrees of freedom.
  expect_one_line_exit_two(base + "--kind camera", "--kind: 'camera' is not a tracker kind", out);
  expect_one_line_exit_two(base + "--rate-hz 60", "--rate-hz does not apply to --kind vectorient",
                           out);
  expect_one_line_exit_two(base + "--kind optical --interval-s 1",
                           "--interval-s does not apply to --kind optical", out);
  expect_one_line_exit_two(base + "--kind navigator --rate-hz 2",
                           "--rate-hz does not apply to --kind navigator", out);
  expect_one_line_exit_two(base + "--kind optical --rate-hz 0", "--rate-hz=0", out);
  expect_one_line_exit_two(base + "--kind optical --noise-mm -1", "--noise-mm=-1", out);
  expect_one_line_exit_two(base + "--kind optical --latency-ms nan", "--latency-ms=nan", out);
  expect_one_line_exit_two(base + "--kind navigator --interval-s 0", "--interval-s=0", out);
  expect_one_line_exit_two(base + "--dof 6", "--dof 6: the correction 'tracker(virtual)'", out);
  expect_one_line_exit_two("scan --effects none -o " + out + " --correction truth --kind optical",
                           "--kind optical needs --correction tracker", out);
}

TEST(Cli, DeviceKindBadOptions) {
  const std::string out = std::string(PMC_BINARY_DIR) + "/cli_bad_device.bin";
  const std::string base = "device --duration-s 1 --out " + out + " ";
  expect_one_line_exit_two(base + "--kind laser", "--kind: 'laser'", out);
  expect_one_line_exit_two(base + "--kind optical --packet paper",
                           "--kind optical sends pose packets: --packet must be pose", out);
  expect_one_line_exit_two(base + "--noise-deg 0.1", "--noise-deg does not apply", out);
  expect_one_line_exit_two(base + "--kind navigator --noise-deg 31", "--noise-deg=31", out);
  expect_one_line_exit_two(base + "--kind optical --calibration x.json",
                           "--calibration applies to --kind vectorient", out);
}

TEST(Cli, ReproduceBadOptions) {
  const std::string out = std::string(PMC_BINARY_DIR) + "/cli_bad_reproduce";
  expect_one_line_exit_two("reproduce fig10 --out " + out, "fig10", out + "/report.html");
  expect_one_line_exit_two("reproduce --threads 0 --out " + out, "--threads", out + "/report.html");
  expect_one_line_exit_two("reproduce fig8 fig9 --out " + out, "one target", out + "/report.html");
}

// The limits of pmc/core/limits.hpp as the CLI applies them: limit + 1 is bad input (exit 2, one
// line naming the option, the value and the range), the limit itself runs.
namespace {
std::string limit_plus_one(int limit) { return std::to_string(limit + 1); }
}  // namespace

TEST(CliLimits, OneAboveEachLimitExitsTwo) {
  using namespace pmc::core;
  const std::string bin = PMC_BINARY_DIR;
  const std::string raw = bin + "/cli_limits.h5", dir = bin + "/cli_limits_reproduce",
                    nii = bin + "/cli_limits.nii.gz", coils = limit_plus_one(kMaxCoils),
                    threads = limit_plus_one(kMaxThreads);
  expect_one_line_exit_two("scan --coils " + coils + " -o " + raw,
                           "--coils=" + coils + " must be in " + range_text(kMaxCoils), raw);
  expect_one_line_exit_two("scan --threads " + threads + " -o " + raw,
                           "--threads=" + threads + " must be in " + range_text(kMaxThreads), raw);
  expect_one_line_exit_two("reproduce --coils " + coils + " --out " + dir,
                           "--coils=" + coils + " must be in " + range_text(kMaxCoils),
                           dir + "/report.html");
  expect_one_line_exit_two("reproduce --threads " + threads + " --out " + dir,
                           "--threads must be in " + range_text(kMaxThreads), dir + "/report.html");
  const std::string segments = limit_plus_one(kMaxReadoutSegments);
  expect_one_line_exit_two(
      "reproduce --readout-segments " + segments + " --out " + dir,
      "--readout-segments=" + segments + " must be in " + range_text(kMaxReadoutSegments),
      dir + "/report.html");
  expect_one_line_exit_two("phantom --matrix " + limit_plus_one(kMaxMatrix) + ",8,8 -o " + nii,
                           range_text(kMaxMatrix), nii);
  const std::string ss = limit_plus_one(kMaxRasterSupersample);
  expect_one_line_exit_two(
      "phantom --matrix 4,4,4 --supersample " + ss + " -o " + nii,
      "--supersample=" + ss + " must be in " + range_text(kMaxRasterSupersample), nii);
}

TEST(CliLimits, TheLimitsRun) {
  using namespace pmc::core;
  const std::string bin = PMC_BINARY_DIR;
  const std::string toml = bin + "/cli_limits_tiny.toml", raw = bin + "/cli_limits_ok.h5",
                    nii = bin + "/cli_limits_ok.nii.gz";
  std::FILE* f = std::fopen(toml.c_str(), "w");
  ASSERT_NE(f, nullptr);
  std::fputs(
      "name = \"tiny\"\nmatrix = [16, 8, 4]\nvoxel_mm = [8.0, 8.0, 16.0]\ntr_ms = 7.5\n"
      "te_ms = 3.76\n",
      f);
  std::fclose(f);
  const std::string n = std::to_string(kMaxCoils);
  EXPECT_EQ(run("scan --protocol " + toml + " --phantom sphere --effects coils --coils " + n +
                " -o " + raw),
            0);
  EXPECT_EQ(run("phantom --name sphere --matrix " + std::to_string(kMaxMatrix) + ",1,1 -o " + nii),
            0);
  EXPECT_EQ(run("phantom --name sphere --matrix 2,2,2 --supersample " +
                std::to_string(kMaxRasterSupersample) + " -o " + nii),
            0);
  EXPECT_NE(std::fopen(raw.c_str(), "r"), nullptr) << raw;
  std::remove(raw.c_str());
  std::remove(nii.c_str());
}
