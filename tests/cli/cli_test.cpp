// End-to-end checks of the pmcsim binary's command-line contract.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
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

// calibrate-frame end to end on pairs derived by hand: X = 90° about z maps x → y and y → −x, so
// B = 20° about x pairs with A = 20° about y, 30° about y with 30° about −x, 10° about z with
// itself.
namespace {
std::string write_text(const std::string& name, const std::string& text) {
  const std::string path = std::string(PMC_BINARY_DIR) + "/" + name;
  std::FILE* f = std::fopen(path.c_str(), "w");
  std::fputs(text.c_str(), f);
  std::fclose(f);
  return path;
}
std::string slurp_text(const std::string& path) {
  std::string text;
  std::FILE* f = std::fopen(path.c_str(), "r");
  for (int c; f && (c = std::fgetc(f)) != EOF;) text.push_back(char(c));
  if (f) std::fclose(f);
  return text;
}
std::string hand_pairs() {
  const double c10 = std::cos(10 * M_PI / 180), s10 = std::sin(10 * M_PI / 180);
  const double c15 = std::cos(15 * M_PI / 180), s15 = std::sin(15 * M_PI / 180);
  const double c5 = std::cos(5 * M_PI / 180), s5 = std::sin(5 * M_PI / 180);
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "sensor_qw,sensor_qx,sensor_qy,sensor_qz,reg_qw,reg_qx,reg_qy,reg_qz\n"
                "%.12f,%.12f,0,0,%.12f,0,%.12f,0\n%.12f,0,%.12f,0,%.12f,%.12f,0,0\n"
                "%.12f,0,0,%.12f,%.12f,0,0,%.12f\n",
                c10, s10, c10, s10, c15, s15, c15, -s15, c5, s5, c5, s5);
  return buf;
}
}  // namespace

TEST(Cli, CalibrateFrameFitsHandDerivedPairs) {
  const std::string pairs = write_text("cli_frame_pairs.csv", hand_pairs());
  const std::string frame = std::string(PMC_BINARY_DIR) + "/cli_frame.txt";
  const std::string out = std::string(PMC_BINARY_DIR) + "/cli_frame_stdout.txt";
  std::remove(frame.c_str());
  const int rc = std::system((std::string(PMCSIM_EXE) + " calibrate-frame " + pairs + " -o " +
                              frame + " >" + out + " 2>&1")
                                 .c_str());
  ASSERT_EQ(WEXITSTATUS(rc), 0) << slurp_text(out);
  const std::string line = slurp_text(out);
  EXPECT_EQ(std::count(line.begin(), line.end(), '\n'), 1) << line;
  for (const char* kv : {"pairs=3 ", "frame_qw=0.707106781 ", "frame_qx=0.000000000 ",
                         "frame_qy=0.000000000 ", "frame_qz=0.707106781 ", "angle_deg=90.0000 ",
                         "residual_max_deg=0.0000 ", "residual_deg=0.0000;0.0000;0.0000 "})
    EXPECT_NE(line.find(kv), std::string::npos) << kv << " not in " << line;
  // FRAME.txt: comments, then the one data line X = (cos 45°, 0, 0, sin 45°).
  const std::string text = slurp_text(frame);
  EXPECT_EQ(text.rfind('#', 0), 0u) << text;
  EXPECT_NE(text.find("\n0.707106781187 0.000000000000 0.000000000000 0.707106781187\n"),
            std::string::npos)
      << text;
  // What calibrate-frame wrote, scan --frame reads (a quick tracker-free scan).
  const std::string raw = std::string(PMC_BINARY_DIR) + "/cli_frame_scan.h5";
  EXPECT_EQ(run("scan --effects none --coils 1 --correction none --frame " + frame + " -o " + raw),
            0);
}

TEST(Cli, CalibrateFrameBadInputs) {
  const std::string frame = std::string(PMC_BINARY_DIR) + "/cli_frame_bad.txt";
  expect_one_line_exit_two("calibrate-frame /nonexistent/p.csv -o " + frame, "/nonexistent/p.csv",
                           frame);
  expect_one_line_exit_two("calibrate-frame -o " + frame, "expected one PAIRS.csv", frame);
  const std::string header = write_text("cli_frame_header.csv", "qw,qx\n1,0\n");
  expect_one_line_exit_two("calibrate-frame " + header + " -o " + frame,
                           "expected sensor_qw,sensor_qx", frame);
  const std::string h = "sensor_qw,sensor_qx,sensor_qy,sensor_qz,reg_qw,reg_qx,reg_qy,reg_qz\n";
  const std::string word = write_text("cli_frame_word.csv", h + "1,0,0,0,1,0,zero,0\n");
  expect_one_line_exit_two("calibrate-frame " + word + " -o " + frame, "row 1 field reg_qy='zero'",
                           frame);
  // Two turns about z: X is free about z.
  const std::string parallel = write_text(
      "cli_frame_parallel.csv", h + "0.98480775,0,0,0.17364818,0.98480775,0,0,0.17364818\n"
                                    "0.96592583,0,0,0.25881905,0.96592583,0,0,0.25881905\n");
  expect_one_line_exit_two("calibrate-frame " + parallel + " -o " + frame, "parallel", frame);
}

TEST(Cli, FrameFlagBadFileExitsTwo) {
  const std::string bad = write_text("cli_frame_not_unit.txt", "# X\n2 0 0 0\n");
  const std::string raw = std::string(PMC_BINARY_DIR) + "/cli_frame_bad_scan.h5";
  expect_one_line_exit_two("scan --effects none --correction tracker --frame " + bad + " -o " + raw,
                           "has norm 2", raw);
  expect_one_line_exit_two("scan --effects none --frame /nonexistent/f.txt -o " + raw,
                           "frame /nonexistent/f.txt: cannot open", raw);
  const std::string dev = std::string(PMC_BINARY_DIR) + "/cli_frame_bad_device.bin";
  expect_one_line_exit_two("device --duration-s 1 --out " + dev + " --frame " + bad, "has norm 2",
                           dev);
  const std::string dir = std::string(PMC_BINARY_DIR) + "/cli_frame_bad_reproduce";
  expect_one_line_exit_two("reproduce fig8 --quick --out " + dir + " --frame " + bad, "has norm 2",
                           dir + "/report.html");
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
