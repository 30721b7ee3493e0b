// The real binaries: `pmcsim tracker --replay F --fast` queried by `pmcsim query`, the contract's
// output lines, exit codes for bad input, and a clean SIGTERM shutdown.
#include <gtest/gtest.h>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "child_process.hpp"
#include "stream_maker.hpp"

using namespace pmc::tracker::test_support;
namespace fw = pmc::firmware;

namespace {

std::string temp_path(const std::string& name) {
  return (std::filesystem::temp_directory_path() / (name + "_" + std::to_string(::getpid())))
      .string();
}

// Writes n packets (mixed formats, some garbage between); returns the newest packet's data.
fw::PacketData write_replay(const std::string& path, int n, bool extended_only) {
  std::mt19937 rng(99);
  std::ofstream f(path, std::ios::binary);
  fw::PacketData last{};
  uint16_t seq = 0;
  for (int i = 0; i < n; ++i) {
    const bool ext = extended_only || i % 3 == 0;
    auto m = make_packet(rng, ext, ext ? seq++ : 0);
    if (i % 50 == 7) {
      const auto g = clean_garbage(rng, 17);
      f.write(reinterpret_cast<const char*>(g.data()), static_cast<std::streamsize>(g.size()));
    }
    f.write(reinterpret_cast<const char*>(m.bytes.data()),
            static_cast<std::streamsize>(m.bytes.size()));
    last = m.data;
  }
  return last;
}

std::string field(const std::string& line, const std::string& key) {
  std::istringstream in(line);
  for (std::string tok; in >> tok;) {
    if (tok.rfind(key + "=", 0) == 0) return tok.substr(key.size() + 1);
  }
  return "";
}

struct Tracker {
  explicit Tracker(const std::vector<std::string>& extra) : proc(args(extra)) {
    const auto line = proc.read_line(30.0);
    if (line && line->rfind("listening=", 0) == 0) endpoint = line->substr(10);
  }
  static std::vector<std::string> args(const std::vector<std::string>& extra) {
    std::vector<std::string> a{PMCSIM_EXE, "tracker"};
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  }
  ChildProcess proc;
  std::string endpoint;
};

}  // namespace

TEST(TrackerCli, ReplayFastThenQueryGivesTheNewestPacketBitIdentical) {
  const std::string file = temp_path("pmc_replay.bin");
  const fw::PacketData newest = write_replay(file, 900, false);
  Tracker t({"--replay", file, "--fast", "--listen", "127.0.0.1:0"});
  ASSERT_FALSE(t.endpoint.empty());
  EXPECT_EQ(t.endpoint.rfind("127.0.0.1:", 0), 0u);
  std::string out;
  ASSERT_EQ(run_program({PMCSIM_EXE, "query", t.endpoint}, &out), 0) << out;
  const std::string status = field(out, "status");
  EXPECT_TRUE(status == "OK" || status == "STALE") << out;
  float q[4];
  ASSERT_EQ(std::sscanf(field(out, "q").c_str(), "%f,%f,%f,%f", &q[0], &q[1], &q[2], &q[3]), 4)
      << out;
  EXPECT_EQ(std::memcmp(q, newest.q_wxyz, sizeof q), 0) << out;
  const double angle = std::stod(field(out, "angle_deg"));
  EXPECT_NEAR(angle,
              2.0 * std::acos(std::fabs(static_cast<double>(newest.q_wxyz[0]))) * 180.0 / M_PI,
              1e-4);
  EXPECT_FALSE(field(out, "axis").empty());
  EXPECT_FALSE(field(out, "age_us").empty());

  ASSERT_EQ(run_program({PMCSIM_EXE, "query", t.endpoint, "--stats"}, &out), 0);
  EXPECT_EQ(field(out, "packets_good"), "900") << out;
  EXPECT_EQ(field(out, "resync_bytes"), std::to_string(18 * 17)) << out;
  EXPECT_EQ(field(out, "packets_lost"), "0") << out;

  ASSERT_EQ(run_program({PMCSIM_EXE, "query", t.endpoint, "--count", "200"}, &out), 0);
  EXPECT_EQ(field(out, "queries"), "200") << out;
  EXPECT_EQ(field(out, "errors"), "0") << out;
  for (const char* k : {"p50_us", "p99_us", "p999_us", "max_us"})
    EXPECT_FALSE(field(out, k).empty()) << k;

  t.proc.signal(SIGTERM);
  EXPECT_EQ(t.proc.wait(), 0);
  std::filesystem::remove(file);
}

// --record-delays: one round trip per row under an rtt_us header, the recording command in the
// comments (the virtual clock's delay file, docs/realtime.md); paced on --interval-ms.
TEST(TrackerCli, RecordDelaysWritesOneRoundTripPerRowPacedOnTheInterval) {
  const std::string file = temp_path("pmc_replay_rec.bin");
  write_replay(file, 300, false);
  Tracker t({"--replay", file, "--fast", "--listen", "127.0.0.1:0"});
  ASSERT_FALSE(t.endpoint.empty());
  const std::string rec = temp_path("pmc_delays.csv");
  std::string out;
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_EQ(run_program({PMCSIM_EXE, "query", t.endpoint, "--count", "40", "--interval-ms", "5",
                         "--record-delays", rec},
                        &out),
            0)
      << out;
  EXPECT_GE(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(),
            39 * 5e-3);
  EXPECT_EQ(field(out, "queries"), "40") << out;
  std::ifstream f(rec);
  std::string line, comments;
  int rows = 0;
  bool header = false;
  while (std::getline(f, line)) {
    if (line.rfind('#', 0) == 0) {
      comments += line + "\n";
    } else if (!header) {
      EXPECT_EQ(line, "rtt_us");
      header = true;
    } else {
      EXPECT_GT(std::stod(line), 0.0) << line;
      ++rows;
    }
  }
  EXPECT_EQ(rows, 40);
  EXPECT_NE(comments.find("by: pmcsim query " + t.endpoint + " --count 40 --interval-ms 5"),
            std::string::npos)
      << comments;
  EXPECT_FALSE(std::filesystem::exists(rec + ".partial"));
  for (const std::vector<std::string>& bad : {std::vector<std::string>{"--record-delays", rec},
                                              {"--interval-ms", "5"},
                                              {"--count", "3", "--interval-ms", "-1"}}) {
    std::vector<std::string> argv{PMCSIM_EXE, "query", t.endpoint};
    argv.insert(argv.end(), bad.begin(), bad.end());
    EXPECT_EQ(run_program(argv, nullptr), 2) << bad.front();
  }
  t.proc.signal(SIGTERM);
  EXPECT_EQ(t.proc.wait(), 0);
  std::filesystem::remove(file);
  std::filesystem::remove(rec);
}

TEST(TrackerCli, NoDataBeforeTheFirstPacketAndLogsAfterSigterm) {
  const std::string file = temp_path("pmc_replay_slow.bin");
  { std::ofstream f(file, std::ios::binary); }  // empty recording: the tracker never gets a packet
  const std::string logs = temp_path("pmc_tracker_cli_logs");
  Tracker t({"--replay", file, "--log-dir", logs});
  ASSERT_FALSE(t.endpoint.empty());
  std::string out;
  ASSERT_EQ(run_program({PMCSIM_EXE, "query", t.endpoint}, &out), 0);
  EXPECT_EQ(out, "status=NO_DATA\n");
  t.proc.signal(SIGTERM);
  EXPECT_EQ(t.proc.wait(), 0);
  std::ifstream q(logs + "/queries.csv");
  std::string header, row;
  std::getline(q, header);
  std::getline(q, row);
  EXPECT_EQ(header, "server_time_us,connection,request_id,status,age_us,packet_count");
  EXPECT_NE(row.find(",NO_DATA,"), std::string::npos) << row;
  std::filesystem::remove_all(logs);
  std::filesystem::remove(file);
}

TEST(TrackerCli, BadInputExitsTwoRuntimeFailureOne) {
  EXPECT_EQ(run_program({PMCSIM_EXE, "tracker"}, nullptr), 2);
  EXPECT_EQ(run_program({PMCSIM_EXE, "tracker", "--replay", "/nonexistent/x.bin"}, nullptr), 2);
  EXPECT_EQ(run_program({PMCSIM_EXE, "tracker", "--replay", "x", "--serial", "/dev/null"}, nullptr),
            2);
  EXPECT_EQ(run_program({PMCSIM_EXE, "tracker", "--replay", "x", "--packet", "json"}, nullptr), 2);
  EXPECT_EQ(
      run_program({PMCSIM_EXE, "tracker", "--serial", "/dev/null", "--baud", "1234"}, nullptr), 2);
  EXPECT_EQ(run_program({PMCSIM_EXE, "tracker", "--serial", "/dev/null"}, nullptr),
            1);  // not a tty
  EXPECT_EQ(run_program({PMCSIM_EXE, "query", "nonsense"}, nullptr), 2);
  EXPECT_EQ(run_program({PMCSIM_EXE, "query", "127.0.0.1:1"}, nullptr), 1);
}
