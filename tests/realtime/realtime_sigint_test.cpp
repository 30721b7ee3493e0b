// SIGINT during a real-time scan (docs/RELIABILITY.md): the TR loop stops, the lines played so far
// are simulated and written to RAW.h5.partial, whose header says it is incomplete; exit 130;
// nothing under RAW.h5 (nor the final log name). A second SIGINT while the played lines are being
// simulated exits at once.
#include <gtest/gtest.h>
#include <ismrmrd/dataset.h>
#include <signal.h>

#include <thread>

#include "realtime_util.hpp"

namespace pmc::realtime_test {
namespace {

class RealtimeInterrupt : public ::testing::Test {
 protected:
  void SetUp() override {
    dev_ = start_device(dir_ / "imu", 5.0);
    ASSERT_TRUE(dev_.proc) << "device did not start";
    tracker_ =
        std::make_unique<e2e::RunningTracker>(std::vector<std::string>{"--serial", dir_ / "imu"});
    ASSERT_FALSE(tracker_->endpoint.empty()) << "tracker did not start";
  }
  void TearDown() override {
    tracker_.reset();
    dev_.proc.reset();
  }
  // Runs the scan, sending SIGINT at each of the given scan times.
  e2e::RunResult scan_interrupted(std::vector<std::string> args,
                                  const std::vector<double>& at_scan_s) {
    e2e::RunOptions o;
    o.timeout_s = 900;
    std::thread interrupter;
    o.on_start = [&](pid_t pid) {
      interrupter = std::thread([&, pid] {
        for (double t : at_scan_s) {
          sleep_until_unix(dev_.epoch_unix_s + t);
          ::kill(pid, SIGINT);
        }
      });
    };
    auto r = e2e::run(args, o);
    interrupter.join();
    return r;
  }

  TempDir dir_{"rt_sigint"};
  Device dev_;
  std::unique_ptr<e2e::RunningTracker> tracker_;
  const std::string out_ = dir_ / "raw.h5", log_ = dir_ / "scan.csv";
};

TEST_F(RealtimeInterrupt, SigintStopsTheLoopAndThePlayedLinesAreWrittenAsPartial) {
  const auto r = scan_interrupted(scan_args(tracker_->endpoint, dev_.epoch, log_, out_), {3.0});
  EXPECT_EQ(r.signal, 0) << "died by signal " << r.signal;
  ASSERT_EQ(r.exit_code, 130) << r.err;
  EXPECT_FALSE(e2e::exists(out_)) << "an interrupted scan must not appear under the final name";
  EXPECT_FALSE(e2e::exists(log_));
  ASSERT_TRUE(e2e::exists(out_ + ".partial"));
  const std::string last_err = e2e::lines(r.err).back();
  EXPECT_EQ(last_err.rfind("pmcsim scan: interrupted: ", 0), 0u) << last_err;
  EXPECT_NE(last_err.find(out_ + ".partial"), std::string::npos) << last_err;

  uint32_t n = 0;
  {  // (ISMRMRD opens read-write: closed before the recon opens the file)
    ISMRMRD::Dataset d((out_ + ".partial").c_str(), "/dataset", false);
    n = d.getNumberOfAcquisitions();
    EXPECT_GT(n, 0u);
    EXPECT_LT(n, uint32_t(kQuickLines));
    std::string xml;
    d.readHeader(xml);
    const std::string says =
        "interrupted: " + std::to_string(n) + " of " + std::to_string(kQuickLines) + " lines";
    EXPECT_NE(xml.find(says), std::string::npos) << "the header does not say '" << says << "'";
    for (uint32_t i = 0; i < n; ++i) {
      ISMRMRD::Acquisition acq;
      d.readAcquisition(i, acq);
      ASSERT_EQ(acq.scan_counter(), i)
          << "the partial file must hold the first lines played, in order";
    }
  }
  // The summary printed and the partial log cover exactly the lines written.
  EXPECT_EQ(field(e2e::lines(r.out).back(), "trs"), double(n));
  const ScanLog log = read_log(log_ + ".partial");
  EXPECT_EQ(log.rows.size(), std::size_t(n));
  // The recon reads it (the missing lines zero-filled, and said so).
  const auto rec = e2e::run(e2e::pmcsim({"recon", out_ + ".partial", "-o", dir_ / "img.nii.gz"}));
  EXPECT_EQ(rec.exit_code, 0) << rec.err;
  EXPECT_NE(rec.err.find("missing"), std::string::npos) << rec.err;
}

TEST_F(RealtimeInterrupt, SecondSigintExitsAtOnce) {
  // Eight coils with every effect on and moving poses: the played lines take many seconds to
  // simulate, so the second SIGINT (1 s after the first) lands while they are simulated.
  auto args = scan_args(tracker_->endpoint, dev_.epoch, log_, out_);
  for (std::size_t i = 0; i + 1 < args.size(); ++i)
    if (args[i] == "--effects") args[i + 1] = "all";
  const auto r = scan_interrupted(args, {2.0, 3.0});
  EXPECT_EQ(r.signal, SIGINT) << "exit code " << r.exit_code << "; stderr:\n" << r.err;
  EXPECT_FALSE(e2e::exists(out_));
}

}  // namespace
}  // namespace pmc::realtime_test
