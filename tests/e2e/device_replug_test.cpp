// The device unplugged and replugged: `pmcsim device --pty --pty-link L` is SIGKILLed (its pty
// closes) while `pmcsim tracker --serial L` serves; a new device process recreates the pty behind
// the same symlink. The tracker must stop serving fresh estimates while the device is gone (STALE,
// never OK), reopen L by itself, and serve OK estimates from the new device.
#include <gtest/gtest.h>

#include <thread>

#include "tracker_util.hpp"

namespace pmc::e2e {
namespace {

namespace pr = tracker::protocol;
using tracker::test_support::ChildProcess;

std::unique_ptr<ChildProcess> start_device(const std::string& link) {
  auto d = std::make_unique<ChildProcess>(std::vector<std::string>{
      PMCSIM_EXE, "device", "--pty", "--pty-link", link, "--duration-s", "60", "--pre-roll-s", "1",
      "--packet", "extended", "--motion", "stationary", "--seed", "3"});
  const auto line = d->read_line(60.0);
  if (!line || line->rfind("pty=", 0) != 0) return nullptr;
  return d;
}

// Queries until `want` is seen or the time runs out; returns how many queries that took.
int query_until(tracker::QueryClient& c, pr::ResponseStatus want, double seconds,
                std::optional<pr::Response>* last) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  int n = 0;
  while (std::chrono::steady_clock::now() < end) {
    ++n;
    *last = c.query(1.0);
    if (*last && (*last)->status == want) return n;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return -1;
}

TEST(DeviceFaults, UnpluggedAndRepluggedBehindTheStableSymlink) {
  TempDir dir("replug");
  const std::string link = dir / "imu";
  auto first = start_device(link);
  ASSERT_TRUE(first) << "device did not start";
  RunningTracker t({"--serial", link, "--packet", "extended"});
  ASSERT_FALSE(t.endpoint.empty());
  tracker::QueryClient client(t.ep());
  std::optional<pr::Response> r;
  ASSERT_GT(query_until(client, pr::ResponseStatus::kOk, 30, &r), 0)
      << "no OK estimate from the first device";
  const auto before = client.stats(5.0);
  ASSERT_TRUE(before.has_value());

  first->signal(SIGKILL);
  first->wait();
  first.reset();
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // > the 50 ms stale timeout
  int ok_while_unplugged = 0;
  for (int i = 0; i < 50; ++i) {
    r = client.query(1.0);
    ASSERT_TRUE(r.has_value()) << "the tracker stopped answering while the device was gone";
    ok_while_unplugged += r->status == pr::ResponseStatus::kOk ? 1 : 0;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  EXPECT_EQ(ok_while_unplugged, 0) << "fresh estimates served with no device";
  EXPECT_EQ(r->status, pr::ResponseStatus::kStale);

  auto second = start_device(link);
  ASSERT_TRUE(second) << "the replugged device could not recreate " << link;
  const int queries = query_until(client, pr::ResponseStatus::kOk, 30, &r);
  ASSERT_GT(queries, 0) << "the tracker did not reopen " << link;
  const auto after = client.stats(5.0);
  ASSERT_TRUE(after.has_value());
  std::printf(
      "replug: OK again after %d queries; packets_good %llu -> %llu, lost %llu, rejected %llu\n",
      queries, static_cast<unsigned long long>(before->packets_good),
      static_cast<unsigned long long>(after->packets_good),
      static_cast<unsigned long long>(after->packets_lost),
      static_cast<unsigned long long>(after->packets_rejected));
  EXPECT_GT(after->packets_good, before->packets_good);
  second->signal(SIGKILL);
  second->wait();
  t.proc.signal(SIGTERM);
  EXPECT_EQ(t.proc.wait(), 0);
}

}  // namespace
}  // namespace pmc::e2e
