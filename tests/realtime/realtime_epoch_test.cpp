// The real-time scan's one clock (docs/realtime.md, "Real time"): without --epoch-unix-s scan time
// 0 is the tracker's device epoch, and a tracker that has none (its stream carries no clock
// packet), or no tracker, is bad input: one line, exit 2, within the bounded wait.
#include <gtest/gtest.h>

#include <chrono>

#include "realtime_util.hpp"

namespace pmc::realtime_test {
namespace {

// Extended packets only: estimates, no clock packet, so the tracker never has a device epoch.
std::string write_stream_without_clock_packets(const TempDir& dir) {
  std::mt19937 rng(5);
  std::string bytes;
  for (uint16_t i = 0; i < 2999; ++i) {
    const auto m = tracker::test_support::make_packet(rng, true, i);
    bytes.append(reinterpret_cast<const char*>(m.bytes.data()), m.bytes.size());
  }
  const std::string path = dir / "stream.bin";
  e2e::write_bytes(path, bytes);
  return path;
}

void expect_no_epoch_exit(const std::string& endpoint, const TempDir& dir, const std::string& why) {
  const std::string out = dir / "raw.h5";
  const auto t0 = std::chrono::steady_clock::now();
  const auto r = e2e::run(scan_args(endpoint, "", dir / "scan.csv", out));
  const double took_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_FALSE(r.timed_out);
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_NE(r.err.find("no --epoch-unix-s and the tracker at " + endpoint + why), std::string::npos)
      << r.err;
  EXPECT_EQ(r.out, "") << "nothing on stdout before the error";
  EXPECT_FALSE(e2e::exists(out));
  EXPECT_FALSE(e2e::exists(out + ".partial"));
  std::printf("exit %d after %.2f s: %s", r.exit_code, took_s, r.err.c_str());
}

TEST(RealtimeEpoch, TrackerWithoutADeviceEpochIsOneLineAndExitTwo) {
  TempDir dir("rt_no_epoch");
  e2e::RunningTracker t({"--replay", write_stream_without_clock_packets(dir), "--packet", "auto"});
  ASSERT_FALSE(t.endpoint.empty());
  expect_no_epoch_exit(t.endpoint, dir, " has no device epoch within 3.0 s");
}

TEST(RealtimeEpoch, NoTrackerIsOneLineAndExitTwo) {
  TempDir dir("rt_no_tracker");
  // A port nothing listens on: the tracker started and stopped.
  std::string endpoint;
  {
    e2e::RunningTracker t({"--replay", write_stream_without_clock_packets(dir)});
    ASSERT_FALSE(t.endpoint.empty());
    endpoint = t.endpoint;
    t.proc.signal(SIGKILL);
    t.proc.wait();
  }
  expect_no_epoch_exit(endpoint, dir, " did not answer within 3.0 s");
}

TEST(RealtimeEpoch, GivenEpochWinsAndOneInThePastIsStillRejected) {
  TempDir dir("rt_past_epoch");
  e2e::RunningTracker t({"--replay", write_stream_without_clock_packets(dir)});
  ASSERT_FALSE(t.endpoint.empty());
  const std::string out = dir / "raw.h5";
  const auto r =
      e2e::run(scan_args(t.endpoint, std::to_string(unix_now_s() - 10.0), dir / "scan.csv", out));
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_NE(r.err.find("in the past"), std::string::npos) << r.err;
  EXPECT_FALSE(e2e::exists(out));
}

}  // namespace
}  // namespace pmc::realtime_test
