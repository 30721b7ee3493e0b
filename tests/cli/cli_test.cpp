// End-to-end checks of the pmcsim binary's command-line contract.
#include <gtest/gtest.h>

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
