// SIGINT during `pmcsim scan`: the issue asks that RAW.h5.partial is then a valid ISMRMRD file of
// the lines done so far, and says so, and that nothing appears under RAW.h5.
#include <gtest/gtest.h>
#include <ismrmrd/dataset.h>

#include <algorithm>
#include <cctype>
#include <thread>

#include "e2e_util.hpp"

namespace pmc::e2e {
namespace {

// DISABLED: seqsim's scan simulates all lines and writes RAW.h5 only at the end
// (seqsim/src/raw_writer.cpp, cli/cmd_scan.cpp), so an interrupted scan leaves nothing; the
// behaviour is for the seqsim helper / the lead to implement (docs/RELIABILITY.md). Enable then.
TEST(Interrupt, DISABLED_SigintDuringScanLeavesAValidPartialFileThatSaysSo) {
  TempDir dir("sigint");
  const std::string out = dir / "raw.h5";
  RunOptions o;
  o.timeout_s = 300;
  std::thread interrupter;
  o.on_start = [&](pid_t pid) {
    interrupter = std::thread([pid, out] {
      // Wait until the scan has begun writing, then give it a moment to get some lines done.
      for (int i = 0; i < 3000 && !exists(out + ".partial"); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
      std::this_thread::sleep_for(std::chrono::milliseconds(500));
      ::kill(pid, SIGINT);
    });
  };
  const RunResult r = run(pmcsim({"scan", "--protocol", "fig9", "--coils", "1", "-o", out}), o);
  interrupter.join();
  EXPECT_NE(r.exit_code, 0) << "the scan finished before SIGINT: make it longer";
  EXPECT_EQ(r.signal, 0) << "died by signal " << r.signal << " instead of handling SIGINT";
  EXPECT_EQ(lines(r.err).empty(), false);
  EXPECT_FALSE(exists(out)) << "an interrupted scan must not appear under the final name";
  ASSERT_TRUE(exists(out + ".partial"));
  ISMRMRD::Dataset d((out + ".partial").c_str(), "/dataset", false);
  const uint32_t n = d.getNumberOfAcquisitions();
  EXPECT_GT(n, 0u);
  EXPECT_LT(n, 228u * 32u);  // fig9 has 7296 lines
  std::string xml;
  d.readHeader(xml);
  std::transform(xml.begin(), xml.end(), xml.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  EXPECT_TRUE(xml.find("partial") != std::string::npos || xml.find("interrupted") != std::string::npos)
      << "the header does not say the file is partial";
}

}  // namespace
}  // namespace pmc::e2e
