#pragma once
// The real-time closed loop as three processes: `pmcsim device --pty --realtime` (paced, prints its
// epoch), `pmcsim tracker --serial PTY` and `pmcsim scan --clock realtime --tracker ADDR:PORT
// --epoch-unix-s T`. Every process is started here and killed by its own pid in teardown.
#include <algorithm>
#include <cmath>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "e2e_util.hpp"
#include "tracker_util.hpp"

namespace pmc::realtime_test {

using e2e::TempDir;
using tracker::test_support::ChildProcess;

// The quick protocol: 64 × 16 lines at TR 7.5 ms.
inline constexpr int kQuickLines = 1024;
inline constexpr double kQuickDuration_s = kQuickLines * 7.5e-3;
inline const char* const kMotion = "fig9-moderate";
inline const char* const kSeed = "4";

struct Device {
  std::unique_ptr<ChildProcess> proc;
  std::string epoch;  // epoch_unix_s as printed
  double epoch_unix_s = 0;
};

// The device along kMotion scaled to the quick scan (as `scan` scales it), pre-roll held still;
// packet: extended, or pose (pose packets and a clock packet a second: the device's epoch reaches
// the tracker).
inline Device start_device(const std::string& link, double pre_roll_s,
                           const std::string& packet = "extended",
                           const std::string& motion = kMotion) {
  Device d;
  std::ostringstream pre, dur;
  pre << pre_roll_s;
  dur << kQuickDuration_s;
  d.proc = std::make_unique<ChildProcess>(std::vector<std::string>{
      PMCSIM_EXE, "device", "--pty", "--pty-link", link, "--realtime", "--motion", motion,
      "--duration-s", dur.str(), "--pre-roll-s", pre.str(), "--packet", packet, "--seed", kSeed});
  for (int i = 0; i < 3; ++i) {
    const auto line = d.proc->read_line(60.0);
    if (!line) break;
    if (line->rfind("epoch_unix_s=", 0) == 0) {
      d.epoch = line->substr(13);
      d.epoch_unix_s = std::stod(d.epoch);
      return d;
    }
  }
  d.proc.reset();
  return d;
}

// The real-time quick scan; an empty epoch leaves --epoch-unix-s out (scan time 0 is then the
// tracker's device epoch).
inline std::vector<std::string> scan_args(const std::string& endpoint, const std::string& epoch,
                                          const std::string& log, const std::string& out,
                                          const std::string& motion = kMotion,
                                          const std::vector<std::string>& extra = {}) {
  std::vector<std::string> a = {"scan",         "--protocol", "quick",     "--clock",   "realtime",
                                "--correction", "tracker",    "--tracker", endpoint,    "--motion",
                                motion,         "--seed",     kSeed,       "--effects", "none",
                                "--log",        log,          "-o",        out};
  if (!epoch.empty()) a.insert(a.begin() + 9, {"--epoch-unix-s", epoch});
  a.insert(a.end(), extra.begin(), extra.end());
  return e2e::pmcsim(a);
}

inline double unix_now_s() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}
inline void sleep_until_unix(double t_s) {
  const double left = t_s - unix_now_s();
  if (left > 0) std::this_thread::sleep_for(std::chrono::duration<double>(left));
}

// "key=value" from a summary-style line; NaN when absent.
inline double field(const std::string& line, const std::string& key) {
  const auto k = line.find(key + "=");
  if (k == std::string::npos || (k > 0 && line[k - 1] != ' ')) return std::nan("");
  return std::strtod(line.c_str() + k + key.size() + 1, nullptr);
}

inline std::string line_starting(const std::string& text, const std::string& prefix) {
  for (const auto& l : e2e::lines(text))
    if (l.rfind(prefix, 0) == 0) return l;
  return {};
}

struct LogRow {
  int tr = 0;
  double t_echo_s = 0;
  double ideal[4] = {1, 0, 0, 0}, applied[4] = {1, 0, 0, 0};
  double age_ms = 0, err_deg = 0;
  std::string status;
  int miss = 0;
  double applied_t_mm[3] = {0, 0, 0}, t_err_mm = 0;
};

struct ScanLog {
  std::string header, last_comment;
  std::vector<LogRow> rows;
};

inline ScanLog read_log(const std::string& path) {
  ScanLog log;
  std::ifstream f(path);
  std::string line;
  std::getline(f, log.header);
  // Rows have the header's columns (docs/realtime.md, "Scan log"); the first 18 are read here.
  const std::size_t columns =
      std::size_t(std::count(log.header.begin(), log.header.end(), ',')) + 1;
  while (std::getline(f, line)) {
    if (line.rfind("# ", 0) == 0) {
      log.last_comment = line.substr(2);
      continue;
    }
    std::vector<std::string> c;
    std::stringstream ss(line);
    for (std::string cell; std::getline(ss, cell, ',');) c.push_back(cell);
    if (c.size() != columns || columns < 18) continue;
    LogRow r;
    r.tr = std::stoi(c[0]);
    r.t_echo_s = std::stod(c[1]);
    for (int i = 0; i < 4; ++i)
      r.ideal[i] = std::stod(c[size_t(2 + i)]), r.applied[i] = std::stod(c[size_t(6 + i)]);
    r.age_ms = std::strtod(c[10].c_str(), nullptr);  // "nan" before the first reply
    r.err_deg = std::stod(c[11]);
    r.status = c[12];
    r.miss = std::stoi(c[13]);
    for (int i = 0; i < 3; ++i) r.applied_t_mm[i] = std::stod(c[size_t(14 + i)]);
    r.t_err_mm = std::stod(c[17]);
    log.rows.push_back(r);
  }
  return log;
}

inline double angle_deg(const double q[4]) {
  return 2.0 * std::acos(std::min(1.0, std::fabs(q[0]))) * 180.0 / M_PI;
}

}  // namespace pmc::realtime_test
