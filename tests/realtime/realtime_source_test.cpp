// RealtimeTrackerSource in-process against a real `pmcsim tracker --replay` of known packets: the
// applied G is built from the served float32 q exactly as the virtual source builds it
// (G = R̂(t)·R̂(t₀)ᵀ), a miss holds G, a cancel stops the loop, a dead tracker never stalls it and a
// restarted one is used. (No device process: this part of the suite runs under TSan by itself.)
#include <gtest/gtest.h>
#include <signal.h>

#include <atomic>
#include <map>
#include <thread>

#include "pmc/loop/realtime_tracker.hpp"
#include "realtime_util.hpp"

namespace pmc::realtime_test {
namespace {

using e2e::q_bits;
using e2e::QBits;
constexpr double kTr_s = 7.5e-3;

// 2999 extended packets of random orientations (seq < 3000: see stream_maker.hpp), replayed at
// 300 packets/s: 10 s of stream.
struct Replay {
  explicit Replay(const TempDir& dir) : path(dir / "stream.bin") {
    std::mt19937 rng(11);
    std::string bytes;
    for (uint16_t i = 0; i < 2999; ++i) {
      const auto m = tracker::test_support::make_packet(rng, true, i);
      sent.emplace(q_bits(m.data.q_wxyz), i);
      bytes.append(reinterpret_cast<const char*>(m.bytes.data()), m.bytes.size());
    }
    e2e::write_bytes(path, bytes);
  }
  std::vector<std::string> args() const { return {"--replay", path, "--packet", "extended"}; }
  std::string path;
  std::map<QBits, int> sent;
};

seqsim::TrTiming timing(int tr) { return {tr, tr * kTr_s, tr * kTr_s + 3.76e-3}; }

Eigen::Quaterniond quat(const std::array<float, 4>& q) {
  return Eigen::Quaterniond(double(q[0]), double(q[1]), double(q[2]), double(q[3])).normalized();
}

bool applied(const loop::TrRecord& r) {
  return !r.miss &&
         (r.status == tracker::EstimateStatus::kOk || r.status == tracker::EstimateStatus::kStale);
}

void play(loop::RealtimeTrackerSource& src, int from, int to) {
  for (int tr = from; tr < to; ++tr) src.rotation(timing(tr));
}

TEST(RealtimeSource, AppliesServedPacketsAsTheVirtualSourceDoes) {
  TempDir dir("rt_source");
  const Replay replay(dir);
  e2e::RunningTracker t(replay.args());
  ASSERT_FALSE(t.endpoint.empty());
  loop::RealtimeTrackerSource src(t.ep(), loop::RealtimeSettings{});
  play(src, 0, 400);
  const auto& recs = src.records();
  ASSERT_EQ(recs.size(), 400u);
  const loop::TrRecord* ref = nullptr;
  int n_applied = 0, misses = 0;
  for (std::size_t i = 0; i < recs.size(); ++i) {
    const auto& r = recs[i];
    EXPECT_EQ(r.tr, int(i));
    misses += r.miss ? 1 : 0;
    if (!applied(r)) {
      if (i > 0) {
        EXPECT_TRUE(r.g.coeffs() == recs[i - 1].g.coeffs()) << "TR " << i << ": G not held";
      }
      continue;
    }
    ++n_applied;
    ASSERT_EQ(replay.sent.count(q_bits(r.q_wxyz.data())), 1u)
        << "TR " << i << ": q is not a sent packet's float32";
    if (!ref) ref = &r;
    const Eigen::Quaterniond g = (quat(r.q_wxyz) * quat(ref->q_wxyz).conjugate()).normalized();
    EXPECT_LT((g.coeffs() - r.g.coeffs()).norm(), 1e-12) << "TR " << i << ": G is not q̂(t)·q̂(t₀)*";
    EXPECT_GT(r.age_ms, 0.0);
  }
  ASSERT_NE(ref, nullptr) << "no estimate applied";
  EXPECT_LT(ref->g.angularDistance(Eigen::Quaterniond::Identity()), 1e-12) << "G(t₀) must be I";
  EXPECT_GT(n_applied, 200);
  EXPECT_LE(src.stats().reconnects, misses);
  std::printf("applied %d of 400, misses %d, drift max %.3f ms\n", n_applied, misses,
              src.stats().max_drift_ms);
}

TEST(RealtimeSource, CancelStopsTheLoopAndLaterTrsAreNotPlayed) {
  TempDir dir("rt_cancel");
  const Replay replay(dir);
  e2e::RunningTracker t(replay.args());
  ASSERT_FALSE(t.endpoint.empty());
  std::atomic<bool> cancel{false};
  loop::RealtimeSettings s;
  s.cancel = &cancel;
  loop::RealtimeTrackerSource src(t.ep(), s);
  play(src, 0, 50);
  cancel = true;
  const Eigen::Quaterniond last = src.records().back().g;
  for (int tr = 50; tr < 1000; ++tr)
    EXPECT_TRUE(src.rotation(timing(tr)).coeffs() == last.coeffs());
  EXPECT_TRUE(src.stopped());
  EXPECT_EQ(src.records().size(), 50u);
}

TEST(RealtimeSource, DeadTrackerIsMissedWithGHeldAndARestartedOneIsUsed) {
  TempDir dir("rt_restart");
  const Replay replay(dir);
  auto t = std::make_unique<e2e::RunningTracker>(replay.args());
  ASSERT_FALSE(t->endpoint.empty());
  const std::string listen = "127.0.0.1:" + t->port();
  loop::RealtimeTrackerSource src(t->ep(), loop::RealtimeSettings{});
  play(src, 0, 100);
  t->proc.signal(SIGKILL);
  t->proc.wait();
  // No server: every TR whose query left after the kill misses, and the loop goes on (bounded
  // connects; a stall would show as TRs played late, which this does not time).
  play(src, 100, 200);
  const auto& r0 = src.records();
  for (int i = 101; i < 200; ++i) {
    EXPECT_TRUE(r0[std::size_t(i)].miss) << "TR " << i << " answered by a dead tracker";
    EXPECT_TRUE(r0[std::size_t(i)].g.coeffs() == r0[100].g.coeffs())
        << "TR " << i << ": G not held";
  }
  std::unique_ptr<e2e::RunningTracker> again;
  std::thread restart(
      [&] { again = std::make_unique<e2e::RunningTracker>(replay.args(), listen); });
  // Only the restarted tracker can answer now; play until it has (or 150 s of TRs, against hangs).
  int ok_after = 0, tr = 200;
  for (; tr < 20000 && ok_after == 0; tr += 100) {
    play(src, tr, tr + 100);
    for (int i = tr; i < tr + 100; ++i) ok_after += applied(src.records()[std::size_t(i)]) ? 1 : 0;
  }
  restart.join();
  ASSERT_TRUE(again && !again->endpoint.empty()) << "restart on " << listen << " failed";
  EXPECT_GT(ok_after, 0) << "the restarted tracker was never used";
  EXPECT_GE(src.stats().reconnects, 1);
  std::printf("restarted tracker used from TR %d on, reconnects %d\n", tr, src.stats().reconnects);
}

}  // namespace
}  // namespace pmc::realtime_test
