// End to end through the real binaries: `pmcsim device` -> pty (or TCP) -> `pmcsim tracker` ->
// `pmcsim query`: the reply's q is bit-identical to the float32 estimate of the device's newest
// packet.
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "child_process.hpp"

using namespace pmc::tracker::test_support;

namespace {

std::string field(const std::string& line, const std::string& key) {
  std::istringstream in(line);
  for (std::string tok; in >> tok;) {
    if (tok.rfind(key + "=", 0) == 0) return tok.substr(key.size() + 1);
  }
  return "";
}

// est_qw..est_qz of the device log's last row (columns 6-9, printed with 9 significant digits).
bool last_logged_estimate(const std::string& path, float q[4]) {
  std::ifstream in(path);
  std::string line, last;
  while (std::getline(in, line)) {
    if (!line.empty() && line[0] != '#' && line[0] != 't') last = line;
  }
  std::vector<std::string> cols;
  std::stringstream ss(last);
  for (std::string c; std::getline(ss, c, ',');) cols.push_back(c);
  if (cols.size() < 9) return false;
  for (int i = 0; i < 4; ++i)
    q[i] = std::strtof(cols[static_cast<std::size_t>(5 + i)].c_str(), nullptr);
  return true;
}

void expect_tracker_has_newest(const std::string& endpoint, const std::string& log) {
  std::string out;
  ASSERT_EQ(run_program({PMCSIM_EXE, "query", endpoint}, &out), 0) << out;
  float got[4], want[4];
  ASSERT_EQ(std::sscanf(field(out, "q").c_str(), "%f,%f,%f,%f", &got[0], &got[1], &got[2], &got[3]),
            4)
      << out;
  ASSERT_TRUE(last_logged_estimate(log, want));
  EXPECT_EQ(std::memcmp(got, want, sizeof got), 0) << out;
  ASSERT_EQ(run_program({PMCSIM_EXE, "query", endpoint, "--stats"}, &out), 0);
  EXPECT_NE(field(out, "packets_good"), "0") << out;
  EXPECT_EQ(field(out, "packets_rejected"), "0") << out;
  EXPECT_EQ(field(out, "packets_lost"), "0") << out;
}

std::string temp_path(const std::string& name) {
  return (std::filesystem::temp_directory_path() / (name + "_" + std::to_string(::getpid())))
      .string();
}

}  // namespace

TEST(EndToEnd, DeviceThroughPtyToTrackerToQuery) {
  for (const char* format : {"extended", "paper"}) {
    const std::string log = temp_path(std::string("pmc_e2e_device_") + format + ".csv");
    ChildProcess device({PMCSIM_EXE, "device", "--pty", "--duration-s", "1", "--pre-roll-s", "1",
                         "--packet", format, "--motion", "wobble", "--log", log});
    const auto pty_line = device.read_line(30.0);
    ASSERT_TRUE(pty_line && pty_line->rfind("pty=", 0) == 0)
        << (pty_line ? *pty_line : "no output");
    ChildProcess tracker(
        {PMCSIM_EXE, "tracker", "--serial", pty_line->substr(4), "--packet", format});
    const auto listening = tracker.read_line(30.0);
    ASSERT_TRUE(listening && listening->rfind("listening=", 0) == 0);
    while (auto line = device.read_line(60.0)) {
    }
    EXPECT_EQ(device.wait(), 0);
    expect_tracker_has_newest(listening->substr(10), log);
    tracker.signal(SIGTERM);
    EXPECT_EQ(tracker.wait(), 0);
    std::filesystem::remove(log);
  }
}

TEST(EndToEnd, DeviceOverTcpToTrackerToQuery) {
  const std::string log = temp_path("pmc_e2e_device_tcp.csv");
  ChildProcess device({PMCSIM_EXE, "device", "--tcp", "127.0.0.1:0", "--duration-s", "2",
                       "--pre-roll-s", "1", "--packet", "extended", "--motion", "wobble", "--log",
                       log});
  const auto tcp_line = device.read_line(30.0);
  ASSERT_TRUE(tcp_line && tcp_line->rfind("tcp=", 0) == 0) << (tcp_line ? *tcp_line : "no output");
  ChildProcess tracker({PMCSIM_EXE, "tracker", "--device-tcp", tcp_line->substr(4)});
  const auto listening = tracker.read_line(30.0);
  ASSERT_TRUE(listening && listening->rfind("listening=", 0) == 0);
  while (auto line = device.read_line(60.0)) {
  }
  EXPECT_EQ(device.wait(), 0);
  expect_tracker_has_newest(listening->substr(10), log);
  tracker.signal(SIGTERM);
  EXPECT_EQ(tracker.wait(), 0);
  std::filesystem::remove(log);
}
