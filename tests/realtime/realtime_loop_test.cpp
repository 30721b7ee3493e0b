// The closed loop in real time with three processes (docs/realtime.md) and the tracker-killed fault
// (docs/RELIABILITY.md): device → pty → tracker ← TCP ← scan on the TR grid. Nothing here asserts a
// duration; the lower bound on the outage's misses follows from the test's own one-second wait.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <thread>

#include "realtime_util.hpp"

namespace pmc::realtime_test {
namespace {

constexpr double kTr_s = 7.5e-3;

class ThreeProcesses : public ::testing::Test {
 protected:
  void SetUp() override {
    dev_ = start_device(link(), 5.0);
    ASSERT_TRUE(dev_.proc) << "device did not start";
    tracker_ = std::make_unique<e2e::RunningTracker>(tracker_args());
    ASSERT_FALSE(tracker_->endpoint.empty()) << "tracker did not start";
  }
  void TearDown() override {  // SIGKILL by pid (ChildProcess) whatever happened
    tracker_.reset();
    restarted_.reset();
    dev_.proc.reset();
  }
  std::string link() const { return dir_ / "imu"; }
  std::vector<std::string> tracker_args() const {
    return {"--serial", link(), "--packet", "extended"};
  }
  double scan_time_now() const { return unix_now_s() - dev_.epoch_unix_s; }

  TempDir dir_{"realtime"};
  Device dev_;
  std::unique_ptr<e2e::RunningTracker> tracker_, restarted_;
  const std::string out_ = dir_ / "raw.h5", log_ = dir_ / "scan.csv";
};

void expect_summary_matches_log(const std::string& summary, const ScanLog& log) {
  EXPECT_EQ(field(summary, "trs"), double(log.rows.size()));
  int misses = 0;
  for (std::size_t i = 0; i < log.rows.size(); ++i) {
    EXPECT_EQ(log.rows[i].tr, int(i));
    misses += log.rows[i].miss;
  }
  EXPECT_EQ(field(summary, "misses"), double(misses)) << "summary and log's miss column disagree";
  EXPECT_EQ(log.last_comment, summary) << "the log's last comment is not the summary line";
}

void expect_recon_reads(const std::string& raw, const TempDir& dir) {
  const auto r = e2e::run(e2e::pmcsim({"recon", raw, "-o", dir / "img.nii.gz"}));
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(e2e::exists(dir / "img.nii.gz"));
}

e2e::RunOptions generous() {
  e2e::RunOptions o;
  o.timeout_s = 900;  // only against hangs (TSan builds are slow)
  return o;
}

TEST_F(ThreeProcesses, QuickScanCompletesWithItsMissesCounted) {
  const auto r = e2e::run(scan_args(tracker_->endpoint, dev_.epoch, log_, out_), generous());
  ASSERT_EQ(r.signal, 0) << r.err;
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string summary = e2e::lines(r.out).back();
  const std::string rt = line_starting(r.out, "realtime: ");
  std::printf("%s\n%s\n", rt.c_str(), summary.c_str());
  EXPECT_EQ(field(summary, "trs"), double(kQuickLines));
  const ScanLog log = read_log(log_);
  ASSERT_EQ(log.rows.size(), std::size_t(kQuickLines));
  expect_summary_matches_log(summary, log);
  // Each reconnect follows a dropped connection, and the loop drops one only at a miss.
  EXPECT_LE(field(rt, "reconnects"), field(summary, "misses"));

  int ok = 0;
  double motion_sq = 0;
  std::vector<double> ages;
  // An OK reply answered this TR's query (sent at the last update) with a packet received less than
  // the tracker's 50 ms stale timeout before: its age is below that plus one TR and this TR's
  // lateness.
  const double fresh_bound_ms = 50.0 + 7.5 + field(rt, "tr_grid_drift_max_ms");
  for (const auto& row : log.rows) {
    ok += row.status == "OK" ? 1 : 0;
    motion_sq += angle_deg(row.ideal) * angle_deg(row.ideal);
    if (!std::isfinite(row.age_ms)) continue;
    EXPECT_GT(row.age_ms, 0.0) << "TR " << row.tr << ": an estimate younger than its sample";
    if (row.status == "OK" && !row.miss) {
      EXPECT_LT(row.age_ms, fresh_bound_ms) << "TR " << row.tr;
    }
    ages.push_back(row.age_ms);
  }
  EXPECT_GT(ok, kQuickLines / 2) << "most TRs should apply a fresh estimate";
  ASSERT_GT(ages.size(), std::size_t(kQuickLines / 2));
  std::nth_element(ages.begin(), ages.begin() + long(ages.size() / 2), ages.end());
  EXPECT_LT(ages[ages.size() / 2], 30.0)
      << "median age: receipt → update is about a packet period + a TR";
  // G = R̂(t)·R̂(t₀)ᵀ must follow A(t)·A(t₀)ᵀ: the corrected error is a fraction of the motion.
  const double motion_rms_deg = std::sqrt(motion_sq / double(log.rows.size()));
  ASSERT_GT(motion_rms_deg, 1.0) << "the motion scenario hardly moved";
  EXPECT_LT(field(summary, "err_rms_deg"), 0.35 * motion_rms_deg)
      << "motion rms " << motion_rms_deg << " deg";
  expect_recon_reads(out_, dir_);
}

TEST_F(ThreeProcesses, TrackerKilledMidScanIsRejoinedAndTheScanFinishes) {
  double t_dead = 0, t_restart = 0;
  std::thread killer;
  e2e::RunOptions o = generous();
  const std::string port = tracker_->port();
  o.on_start = [&](pid_t) {
    killer = std::thread([&] {
      sleep_until_unix(dev_.epoch_unix_s + 2.0);
      tracker_->proc.signal(SIGKILL);
      tracker_->proc.wait();
      t_dead = scan_time_now();
      std::this_thread::sleep_for(std::chrono::seconds(1));
      t_restart = scan_time_now();
      restarted_ = std::make_unique<e2e::RunningTracker>(tracker_args(), "127.0.0.1:" + port);
    });
  };
  const auto r = e2e::run(scan_args(tracker_->endpoint, dev_.epoch, log_, out_), o);
  killer.join();
  ASSERT_TRUE(restarted_ && !restarted_->endpoint.empty())
      << "the tracker did not restart on port " << port;
  ASSERT_EQ(r.signal, 0) << r.err;
  ASSERT_EQ(r.exit_code, 0) << "the scan must finish under the hold policy: " << r.err;
  const std::string summary = e2e::lines(r.out).back();
  const std::string rt = line_starting(r.out, "realtime: ");
  std::printf("tracker dead at t=%.3f s, restart begun at t=%.3f s\n%s\n%s\n", t_dead, t_restart,
              rt.c_str(), summary.c_str());
  const ScanLog log = read_log(log_);
  ASSERT_EQ(log.rows.size(), std::size_t(kQuickLines));
  expect_summary_matches_log(summary, log);
  ASSERT_LT(t_restart, kQuickDuration_s - 1.0)
      << "the machine was too slow: the outage did not fit in the scan";

  // Every TR whose query left after the tracker died and whose update came before the restart
  // began had no server to answer: a miss, with the orientation held.
  const LogRow* held = nullptr;
  int outage = 0;
  for (const auto& row : log.rows) {
    const double t_update = row.tr * kTr_s;
    if (t_update < t_dead + kTr_s || t_update > t_restart) continue;
    EXPECT_EQ(row.miss, 1) << "TR " << row.tr << " answered by a dead tracker";
    if (!held) held = &row;
    for (int i = 0; i < 4; ++i)
      EXPECT_EQ(row.applied[i], held->applied[i]) << "TR " << row.tr << " not held";
    ++outage;
  }
  ASSERT_NE(held, nullptr) << "no TR fell inside the outage";
  EXPECT_GE(outage, 100);  // ≥ 1 s of TR grid
  EXPECT_GE(field(summary, "misses"), double(outage));
  // The restarted tracker was reconnected to and its estimates applied.
  int ok_after = 0;
  double moved_from_held_deg = 0;
  for (const auto& row : log.rows) {
    if (row.tr * kTr_s <= t_restart || row.miss || row.status != "OK") continue;
    ++ok_after;
    const double dot =
        std::fabs(row.applied[0] * held->applied[0] + row.applied[1] * held->applied[1] +
                  row.applied[2] * held->applied[2] + row.applied[3] * held->applied[3]);
    moved_from_held_deg =
        std::max(moved_from_held_deg, 2.0 * std::acos(std::min(1.0, dot)) * 180.0 / M_PI);
  }
  EXPECT_GT(ok_after, 50) << "no fresh estimates after the restart";
  EXPECT_GT(moved_from_held_deg, 0.05)
      << "the applied rotation never left the held value after the restart";
  EXPECT_GE(field(rt, "reconnects"), 1.0);
  expect_recon_reads(out_, dir_);
}

// One clock: the device sends pose packets and a clock packet a second, the tracker times scan
// time 0 from them, and a scan without --epoch-unix-s takes its TR grid from the tracker's epoch
// (protocol v2); the virtual clock's run of the same scan is the comparison (a given epoch:
// ThreeProcesses.*, RealtimeEpoch.GivenEpochWinsAndOneInThePastIsStillRejected).
class OneClock : public ::testing::Test {
 protected:
  virtual std::string motion() const { return kMotion; }
  virtual std::vector<std::string> extra() const { return {}; }
  void SetUp() override {
    dev_ = start_device(dir_ / "imu", 5.0, "pose", motion());
    ASSERT_TRUE(dev_.proc) << "device did not start";
    // The device's printed epoch on our steady clock, to compare the tracker's with.
    const double steady_now =
        std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
    device_scan0_steady_s_ = steady_now + (dev_.epoch_unix_s - unix_now_s());
    tracker_ = std::make_unique<e2e::RunningTracker>(
        std::vector<std::string>{"--serial", dir_ / "imu", "--packet", "pose"});
    ASSERT_FALSE(tracker_->endpoint.empty()) << "tracker did not start";
  }
  void TearDown() override {
    tracker_.reset();
    dev_.proc.reset();
  }
  // Runs the quick scan (epoch empty: from the tracker) and checks what both runs must satisfy;
  // returns the summary line.
  std::string scan(const std::string& epoch) {
    const auto r =
        e2e::run(scan_args(tracker_->endpoint, epoch, log_, out_, motion(), extra()), generous());
    EXPECT_EQ(r.signal, 0) << r.err;
    EXPECT_EQ(r.exit_code, 0) << r.err;
    if (r.exit_code != 0 || r.out.empty()) return {};
    out_text_ = r.out;
    const std::string summary = e2e::lines(r.out).back();
    std::printf("%s\n%s\n%s\n", line_starting(r.out, "epoch: ").c_str(),
                line_starting(r.out, "realtime: ").c_str(), summary.c_str());
    EXPECT_EQ(summary.rfind("trs=", 0), 0u) << "the summary must be the last stdout line";
    EXPECT_EQ(field(summary, "trs"), double(kQuickLines));
    const ScanLog log = read_log(log_);
    EXPECT_EQ(log.rows.size(), std::size_t(kQuickLines));
    expect_summary_matches_log(summary, log);
    return summary;
  }

  // The same scan on the virtual clock (the loop's own latency, no clock to misalign): its
  // err_rms_deg is what the real-time loop reaches when its scan time 0 is the device's. One
  // millisecond of misaligned epoch adds about 0.025° to it in this scenario (delay_fit_ms ≈ 16 ms
  // for ≈ 0.4°).
  double virtual_err_rms_deg() {
    std::vector<std::string> a = {"scan",
                                  "--protocol",
                                  "quick",
                                  "--correction",
                                  "tracker",
                                  "--motion",
                                  motion(),
                                  "--seed",
                                  kSeed,
                                  "--effects",
                                  "none",
                                  "-o",
                                  dir_ / "virtual.h5"};
    for (const std::string& e : extra()) a.push_back(e);
    if (!extra().empty()) a.insert(a.end(), {"--packet", "pose"});
    const auto r = e2e::run(e2e::pmcsim(a));
    EXPECT_EQ(r.exit_code, 0) << r.err;
    const std::string summary = r.out.empty() ? "" : e2e::lines(r.out).back();
    std::printf("virtual clock: %s\n", summary.c_str());
    return field(summary, "err_rms_deg");
  }
  static constexpr double kErrMarginDeg = 0.05;  // ≈ 2 ms of epoch error

  TempDir dir_{"oneclock"};
  Device dev_;
  double device_scan0_steady_s_ = 0;
  std::unique_ptr<e2e::RunningTracker> tracker_;
  std::string out_text_;
  const std::string out_ = dir_ / "raw.h5", log_ = dir_ / "scan.csv";
};

TEST_F(OneClock, QuickScanWithoutEpochFlagTakesTheDevicesEpochFromTheTracker) {
  const std::string summary = scan("");
  ASSERT_FALSE(summary.empty());
  const std::string epoch = line_starting(out_text_, "epoch: ");
  ASSERT_EQ(epoch.rfind("epoch: source=tracker ", 0), 0u) << out_text_;
  EXPECT_NE(epoch.find(" clock=same "), std::string::npos) << epoch;
  // The tracker's scan time 0 is the device's (what it printed, on our steady clock), to within
  // the serial link and the clock packets' receipt jitter.
  const double tracker_scan0_s = field(epoch, "scan0_server_time_us") * 1e-6;
  const double diff_ms = (tracker_scan0_s - device_scan0_steady_s_) * 1e3;
  std::printf("tracker scan0 - device epoch_unix_s on steady: %.3f ms\n", diff_ms);
  EXPECT_LT(std::fabs(diff_ms), 2.0);
  const double virt = virtual_err_rms_deg();
  ASSERT_TRUE(std::isfinite(virt));
  EXPECT_LE(field(summary, "err_rms_deg"), virt + kErrMarginDeg);
  expect_recon_reads(out_, dir_);
}

// A milder motion, and the prediction that takes out the loop's latency: a three-process scan
// without --epoch-unix-s (scan time 0 from the tracker's device epoch) predicts as the virtual
// clock does — the fitted delay within 3 ms of zero, err_rms within 0.01° of the virtual clock's
// (≈ 0.4 ms of epoch error at this motion). What remains is the device's own error on the static
// lines (≈ 0.11° for this seed; docs/realtime.md, "One clock: the scan's epoch").
class OneClockPredicted : public OneClock {
 protected:
  std::string motion() const override { return "fig9-mild"; }
  std::vector<std::string> extra() const override { return {"--predict", "constant-rate"}; }
};

TEST_F(OneClockPredicted, MildQuickScanWithoutEpochFlagPredictsAsTheVirtualClock) {
  const std::string summary = scan("");
  ASSERT_FALSE(summary.empty());
  ASSERT_EQ(line_starting(out_text_, "epoch: ").rfind("epoch: source=tracker ", 0), 0u)
      << out_text_;
  const double virt = virtual_err_rms_deg();
  std::printf("real time %.4f deg, virtual clock %.4f deg\n", field(summary, "err_rms_deg"), virt);
  EXPECT_LE(field(summary, "err_rms_deg"), virt + 0.01);
  EXPECT_LE(std::fabs(field(summary, "delay_fit_ms")), 3.0);
  EXPECT_LT(field(summary, "err_rms_deg"), field(summary, "err_rms_deg_unpredicted"));
}

}  // namespace
}  // namespace pmc::realtime_test
