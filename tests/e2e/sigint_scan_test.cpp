// SIGINT during a virtual-clock `pmcsim scan` (docs/RELIABILITY.md): RAW.h5.partial must be a valid
// ISMRMRD file of the lines done so far and say so ("interrupted: N of M lines" in its header, a
// stderr line), exit 130, nothing under RAW.h5. The real-time clock's case (the TR loop stopped,
// the lines played simulated) is tests/realtime/realtime_sigint_test.cpp.
#include <gtest/gtest.h>
#include <ismrmrd/dataset.h>

#include <thread>

#include "child_process.hpp"
#include "e2e_util.hpp"

namespace pmc::e2e {
namespace {

constexpr uint32_t kFig9Lines = 228u * 32u;

struct Interrupted {
  int status = -1;  // exit status, or 128 + signal
  std::string err;
};

// Runs `pmcsim ARGS` with stderr in a file and sends SIGINT once stderr shows `when`.
Interrupted scan_interrupted_at(const TempDir& dir, const std::vector<std::string>& args,
                                const std::string& when) {
  const std::string err_path = dir / "stderr.txt";
  std::vector<std::string> argv{"/bin/sh", "-c", "exec \"$0\" \"$@\" 2>\"" + err_path + "\"",
                                PMCSIM_EXE};
  argv.insert(argv.end(), args.begin(), args.end());
  tracker::test_support::ChildProcess child(argv);  // exec keeps the pid: the signal reaches pmcsim
  for (int i = 0; i < 6000 && read_bytes(err_path).find(when) == std::string::npos; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  child.signal(SIGINT);
  while (child.read_line(900.0)) {
  }
  Interrupted r;
  r.status = child.wait();
  r.err = read_bytes(err_path);
  return r;
}

struct PartialFile {
  uint32_t acquisitions = 0;
  std::string header;
};

PartialFile read_partial(const std::string& path) {
  PartialFile p;
  ISMRMRD::Dataset d(path.c_str(), "/dataset", false);
  p.acquisitions = d.getNumberOfAcquisitions();
  d.readHeader(p.header);
  return p;
}

// Whatever the engine could finish, the file holds exactly that many lines and says how many.
TEST(Interrupt, SigintDuringAVirtualScanLeavesAValidPartialFileThatSaysSo) {
  TempDir dir("sigint");
  const std::string out = dir / "raw.h5";
  const auto r = scan_interrupted_at(dir, {"scan", "--protocol", "fig9", "--coils", "1", "-o", out},
                                     "engine: fine grid");
  EXPECT_EQ(r.status, 130) << r.err;
  const auto err = lines(r.err);
  ASSERT_FALSE(err.empty());
  EXPECT_EQ(err.back().rfind("pmcsim scan: interrupted: " + out + ".partial holds ", 0), 0u)
      << err.back();
  EXPECT_FALSE(exists(out)) << "an interrupted scan must not appear under the final name";
  ASSERT_TRUE(exists(out + ".partial"));
  const PartialFile p = read_partial(out + ".partial");
  EXPECT_GT(p.acquisitions, 0u);
  EXPECT_LE(p.acquisitions, kFig9Lines);
  const std::string says =
      "interrupted: " + std::to_string(p.acquisitions) + " of " + std::to_string(kFig9Lines);
  EXPECT_NE(p.header.find(says), std::string::npos) << "the header does not say '" << says << "'";
  const auto rec = run(pmcsim({"recon", out + ".partial", "-o", dir / "img.nii.gz"}), RunOptions{});
  EXPECT_EQ(rec.exit_code, 0) << rec.err;
}

// The engine stops between its time nodes / line blocks (EngineHooks::cancel): fewer lines than
// the protocol's, and they are the first ones in TR order.
TEST(Interrupt, SigintStopsTheVirtualEngineBeforeItsLastLine) {
  TempDir dir("sigint_engine");
  const std::string out = dir / "raw.h5";
  const auto r = scan_interrupted_at(dir, {"scan", "--protocol", "fig9", "--coils", "1", "-o", out},
                                     "engine: fine grid");
  EXPECT_EQ(r.status, 130) << r.err;
  ASSERT_TRUE(exists(out + ".partial"));
  {
    ISMRMRD::Dataset d((out + ".partial").c_str(), "/dataset", false);
    const uint32_t n = d.getNumberOfAcquisitions();
    EXPECT_GT(n, 0u);
    EXPECT_LT(n, kFig9Lines) << "the engine did not stop";
    for (uint32_t i = 0; i < n; i += 97) {
      ISMRMRD::Acquisition acq;
      d.readAcquisition(i, acq);
      EXPECT_EQ(acq.scan_counter(), i) << "not the first lines in TR order";
    }
  }
}

}  // namespace
}  // namespace pmc::e2e
