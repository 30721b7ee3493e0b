#include "loop_measure.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <optional>
#include <thread>
#include <vector>

#include "pmc/board/emulator.hpp"
#include "pmc/loop/realtime_tracker.hpp"
#include "pmc/tracker/endpoint.hpp"

namespace pmc::experiments {

namespace {

// A child with stdout on a pipe and stderr to a file, stopped by its pid (SIGTERM, then SIGKILL)
// when it goes out of scope, and sent SIGTERM by the kernel if this process dies first
// (PR_SET_PDEATHSIG), so neither device nor tracker outlives a killed reproduce. Between fork and
// exec the child makes only async-signal-safe calls (this process has threads).
class Child {
 public:
  Child(std::vector<std::string> argv, const std::string& stderr_path) {
    int fds[2];
    if (::pipe2(fds, O_CLOEXEC) != 0) return;
    const int err_fd = ::open(stderr_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    std::vector<char*> args;
    args.reserve(argv.size() + 1);
    for (auto& a : argv) args.push_back(a.data());
    args.push_back(nullptr);
    const pid_t parent = ::getpid();
    pid_ = ::fork();
    if (pid_ == 0) {
      ::prctl(PR_SET_PDEATHSIG, SIGTERM);
      if (::getppid() != parent) ::_exit(127);  // the parent died before prctl
      ::dup2(fds[1], 1);
      if (err_fd >= 0) ::dup2(err_fd, 2);
      ::execv(args[0], args.data());
      ::_exit(127);
    }
    ::close(fds[1]);
    if (err_fd >= 0) ::close(err_fd);
    if (pid_ < 0) {
      ::close(fds[0]);
      return;
    }
    out_ = fds[0];
  }
  ~Child() {
    stop();
    if (out_ >= 0) ::close(out_);
  }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;
  bool started() const { return pid_ > 0; }

  // The value of the first stdout line starting with `prefix`, within timeout_s.
  std::optional<std::string> value_of(const std::string& prefix, double timeout_s) {
    const double deadline = tracker::host_now_s() + timeout_s;
    for (;;) {
      for (auto nl = buffer_.find('\n'); nl != std::string::npos; nl = buffer_.find('\n')) {
        const std::string line = buffer_.substr(0, nl);
        buffer_.erase(0, nl + 1);
        if (line.rfind(prefix, 0) == 0) return line.substr(prefix.size());
      }
      const double left = deadline - tracker::host_now_s();
      if (out_ < 0 || left <= 0) return std::nullopt;
      pollfd p{out_, POLLIN, 0};
      if (::poll(&p, 1, int(left * 1e3) + 1) <= 0) continue;
      char buf[1024];
      const ssize_t n = ::read(out_, buf, sizeof buf);
      if (n <= 0) return std::nullopt;  // exited
      buffer_.append(buf, std::size_t(n));
    }
  }

  void stop() {
    if (pid_ <= 0) return;
    ::kill(pid_, SIGTERM);
    for (int i = 0; i < 200; ++i) {  // 2 s
      if (::waitpid(pid_, nullptr, WNOHANG) == pid_) {
        pid_ = -1;
        return;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    ::kill(pid_, SIGKILL);
    ::waitpid(pid_, nullptr, 0);
    pid_ = -1;
  }

 private:
  pid_t pid_ = -1;
  int out_ = -1;
  std::string buffer_;
};

std::string last_line_of(const std::string& path) {
  std::ifstream f(path);
  std::string line, last;
  while (std::getline(f, line))
    if (!line.empty()) last = line;
  return last.empty() ? "no message" : last;
}

struct TempDir {
  std::string path;
  TempDir() {
    char tmpl[] = "/tmp/pmc_loop_XXXXXX";
    if (::mkdtemp(tmpl)) path = tmpl;
  }
  ~TempDir() {
    std::error_code ec;
    if (!path.empty()) std::filesystem::remove_all(path, ec);
  }
};

// packets_good and the host time it was read at (midpoint of the stats round trip).
std::optional<std::pair<std::uint64_t, double>> packets_now(const tracker::Endpoint& ep) {
  tracker::QueryClient c(ep);
  if (!c.connect(1.0)) return std::nullopt;
  const double t0 = tracker::host_now_s();
  const auto s = c.stats(1.0);
  const double t1 = tracker::host_now_s();
  if (!s) return std::nullopt;
  return std::pair{s->packets_good, 0.5 * (t0 + t1)};
}

LoopMeasurement fail(LoopMeasurement m, std::string reason) {
  m.ok = false;
  m.reason = std::move(reason);
  return m;
}

}  // namespace

std::string self_exe() {
  std::error_code ec;
  const auto p = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? std::string("pmcsim") : p.string();
}

LoopMeasurement measure_loop(const LoopMeasureOptions& o) {
  const auto t_start = std::chrono::steady_clock::now();
  LoopMeasurement m;
  m.configured_rate_hz =
      board::DeviceConfig::defaults(board::Imperfections::kAll, o.seed).board.sample_rate_hz;
  ::signal(SIGPIPE, SIG_IGN);
  TempDir dir;
  if (dir.path.empty()) return fail(m, "no temporary directory");
  const std::string exe = o.pmcsim_exe.empty() ? self_exe() : o.pmcsim_exe;
  char dur[32], seed[32];
  std::snprintf(dur, sizeof dur, "%.3f", o.trs * o.tr_s + 20.0);
  std::snprintf(seed, sizeof seed, "%llu", static_cast<unsigned long long>(o.seed));
  const std::string link = dir.path + "/imu";
  Child device({exe, "device", "--pty", "--pty-link", link, "--realtime", "--duration-s", dur,
                "--pre-roll-s", "0.5", "--packet", "extended", "--seed", seed},
               dir.path + "/device.err");
  if (!device.started()) return fail(m, "cannot start " + exe + " device");
  if (!device.value_of("epoch_unix_s=", o.start_timeout_s))
    return fail(m, "device did not start (" + last_line_of(dir.path + "/device.err") + ")");
  Child trk({exe, "tracker", "--serial", link, "--packet", "extended"}, dir.path + "/tracker.err");
  if (!trk.started()) return fail(m, "cannot start " + exe + " tracker");
  const auto listening = trk.value_of("listening=", o.start_timeout_s);
  if (!listening)
    return fail(m, "tracker did not start (" + last_line_of(dir.path + "/tracker.err") + ")");
  tracker::Endpoint ep;
  try {
    ep = tracker::parse_endpoint(*listening, "reproduce");
  } catch (const std::exception& e) {
    return fail(m, std::string("tracker printed a bad endpoint: ") + e.what());
  }
  {  // the first packet through the pty
    tracker::QueryClient c(ep);
    bool served = false;
    const double deadline = tracker::host_now_s() + o.start_timeout_s;
    while (!served && tracker::host_now_s() < deadline) {
      const auto r = c.query(0.5);
      served = r && r->status == tracker::protocol::ResponseStatus::kOk;
      if (!served) std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    if (!served) return fail(m, "no packet reached the tracker");
  }
  const auto before = packets_now(ep);
  if (!before) return fail(m, "no stats reply from the tracker");

  // The real-time TR loop: queries on the TR grid, misses and ages as in `scan --clock realtime`.
  loop::RealtimeSettings rs;
  rs.tr_s = o.tr_s;
  loop::RealtimeTrackerSource src(ep, rs);
  for (int tr = 0; tr < o.trs; ++tr)
    src.rotation(seqsim::TrTiming{tr, tr * o.tr_s, tr * o.tr_s + 0.5 * o.tr_s});
  const auto after = packets_now(ep);
  if (!after) return fail(m, "no stats reply from the tracker after the TR loop");
  if (!(after->second > before->second)) return fail(m, "no time passed over the TR loop");
  m.packets_per_s = double(after->first - before->first) / (after->second - before->second);
  std::vector<double> ages;
  for (const auto& r : src.records()) {
    m.misses += r.miss ? 1 : 0;
    if (std::isfinite(r.age_ms)) ages.push_back(r.age_ms);
  }
  m.trs = int(src.records().size());
  m.drift_max_ms = src.stats().max_drift_ms;
  if (ages.empty()) return fail(m, "the TR loop applied no estimate");
  std::sort(ages.begin(), ages.end());
  m.age_p50_ms = ages[(ages.size() - 1) / 2];
  m.age_max_ms = ages.back();

  // The burst: one connection, N queries back to back (pmcsim query --count N).
  tracker::QueryClient c(ep);
  if (!c.connect(1.0)) return fail(m, "cannot connect for the query burst");
  std::vector<double> rtt_us;
  rtt_us.reserve(std::size_t(o.burst_queries));
  for (int i = 0; i < o.burst_queries; ++i) {
    const double t0 = tracker::host_now_s();
    const auto r = c.query(1.0);
    const double t1 = tracker::host_now_s();
    if (!r || tracker::protocol::is_error(r->status)) {
      ++m.burst_errors;
      continue;
    }
    rtt_us.push_back((t1 - t0) * 1e6);
  }
  m.burst_queries = o.burst_queries;
  if (rtt_us.empty()) return fail(m, "no query of the burst was answered");
  m.rtt = tracker::summarize_latencies(rtt_us);
  trk.stop();
  device.stop();
  m.ok = true;
  m.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  return m;
}

void add_loop_summary(std::map<std::string, std::string>& summary, const LoopMeasureOptions& o,
                      const LoopMeasurement& m) {
  static const char* const kKeys[] = {"loop_packets_per_s",       "loop_query_p50_us",
                                      "loop_query_p99_us",        "loop_query_p999_us",
                                      "loop_realtime_trs",        "loop_realtime_misses",
                                      "loop_realtime_age_p50_ms", "loop_realtime_age_max_ms"};
  char buf[320];
  if (!m.ok) {
    for (const char* k : kKeys) summary[k] = "not measured: " + m.reason;
  } else {
    auto put = [&](const char* k, int decimals, double v) {
      std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
      summary[k] = buf;
    };
    put("loop_packets_per_s", 2, m.packets_per_s);
    put("loop_query_p50_us", 1, m.rtt.p50_us);
    put("loop_query_p99_us", 1, m.rtt.p99_us);
    put("loop_query_p999_us", 1, m.rtt.p999_us);
    summary["loop_realtime_trs"] = std::to_string(m.trs);
    summary["loop_realtime_misses"] = std::to_string(m.misses);
    put("loop_realtime_age_p50_ms", 3, m.age_p50_ms);
    put("loop_realtime_age_max_ms", 3, m.age_max_ms);
  }
  std::snprintf(buf, sizeof buf,
                "device --pty --realtime (configured %g Hz) -> pty -> tracker; %d-TR real-time "
                "loop at TR %g ms (in process, no engine); %d queries back to back%s",
                m.configured_rate_hz, o.trs, o.tr_s * 1e3, o.burst_queries,
                m.ok ? "" : " (failed)");
  summary["loop_setup"] = buf;
  if (m.ok) {
    std::snprintf(buf, sizeof buf, "%.1f", m.wall_s);
    summary["loop_measure_wall_s"] = buf;
  }
}

}  // namespace pmc::experiments
