// End-to-end checks of the pmcsim binary's command-line contract.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <string>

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
}

TEST(Cli, ReproduceBadOptions) {
  const std::string out = std::string(PMC_BINARY_DIR) + "/cli_bad_reproduce";
  expect_one_line_exit_two("reproduce fig10 --out " + out, "fig10", out + "/report.html");
  expect_one_line_exit_two("reproduce --threads 0 --out " + out, "--threads", out + "/report.html");
  expect_one_line_exit_two("reproduce fig8 fig9 --out " + out, "one target", out + "/report.html");
}
