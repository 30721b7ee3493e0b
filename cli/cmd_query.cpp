// pmcsim query: ask a running tracker for the newest orientation, its round trip, or its counters.
#include <chrono>
#include <cinttypes>
#include <csignal>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "command.hpp"
#include "pmc/core/error.hpp"
#include "pmc/tracker/client.hpp"

namespace {

using namespace pmc::tracker;

void print_reply(const protocol::Response& r) {
  if (r.status == protocol::ResponseStatus::kNoData) {
    std::printf("status=NO_DATA\n");
    return;
  }
  const AxisAngle a = axis_angle_deg(r.q_wxyz);
  std::printf(
      "status=%s q=%.9g,%.9g,%.9g,%.9g angle_deg=%.6f axis=%.6f,%.6f,%.6f age_us=%" PRIu32 "\n",
      protocol::response_status_name(r.status), static_cast<double>(r.q_wxyz[0]),
      static_cast<double>(r.q_wxyz[1]), static_cast<double>(r.q_wxyz[2]),
      static_cast<double>(r.q_wxyz[3]), a.angle_deg, a.axis[0], a.axis[1], a.axis[2], r.age_us);
}

// The version-2 fields, one line after the version-1 line (or after status=NO_DATA).
void print_reply_v2(const protocol::Response& r) {
  std::printf(
      "translation_mm=%.9g,%.9g,%.9g translation_valid=%d rate_rad_s=%.9g,%.9g,%.9g "
      "rate_valid=%d scan0_device_time_us=%" PRIu32 " scan0_server_time_us=%" PRIu64
      " scan0_valid=%d\n",
      static_cast<double>(r.t_mm[0]), static_cast<double>(r.t_mm[1]),
      static_cast<double>(r.t_mm[2]), r.translation_valid() ? 1 : 0,
      static_cast<double>(r.rate_rad_s[0]), static_cast<double>(r.rate_rad_s[1]),
      static_cast<double>(r.rate_rad_s[2]), r.rate_valid() ? 1 : 0, r.scan0_device_time_us,
      r.scan0_server_time_us, r.scan0_valid() ? 1 : 0);
}

int run_stats(QueryClient& client, double timeout_s, uint8_t version) {
  const auto s = client.stats(timeout_s, version);
  if (!s)
    throw pmc::runtime_failure("query: no stats reply within " + std::to_string(timeout_s) + " s");
  std::printf("packets_good=%" PRIu64 " packets_rejected=%" PRIu64 " resync_bytes=%" PRIu64
              " packets_lost=%" PRIu64 " bytes_in=%" PRIu64 " queries_answered=%" PRIu64
              " requests_bad=%" PRIu64 " connections_accepted=%" PRIu64
              " connections_timed_out=%" PRIu64 " connections_open=%" PRIu64 "\n",
              s->packets_good, s->packets_rejected, s->resync_bytes, s->packets_lost, s->bytes_in,
              s->queries_answered, s->requests_bad, s->connections_accepted,
              s->connections_timed_out, s->connections_open);
  return 0;
}

// One query at a time; with interval_s > 0 the queries leave on an absolute grid of that period
// (as the TR loop sends them), else back to back. record: one round trip per row (µs), with the
// command that recorded it in the header, written via FILE.partial.
int run_count(QueryClient& client, long count, double timeout_s, double interval_s,
              const std::string& record, const std::string& command, uint8_t version) {
  std::vector<double> rtt_us;
  rtt_us.reserve(static_cast<std::size_t>(count));
  long errors = 0;
  const auto grid0 = std::chrono::steady_clock::now();
  for (long i = 0; i < count; ++i) {
    if (interval_s > 0)
      std::this_thread::sleep_until(grid0 +
                                    std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                        std::chrono::duration<double>(double(i) * interval_s)));
    const double t0 = host_now_s();
    const auto r = client.query(timeout_s, version);
    const double t1 = host_now_s();
    if (!r || protocol::is_error(r->status)) {
      ++errors;
      if (!r) client.connect(timeout_s);  // a timed-out reply would desynchronise the stream
      continue;
    }
    rtt_us.push_back((t1 - t0) * 1e6);
  }
  if (!record.empty()) {
    const std::string tmp = record + ".partial";
    std::ofstream f(tmp);
    char when[32];
    const std::time_t now = std::time(nullptr);
    std::strftime(when, sizeof when, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&now));
    f << "# query round trips on a real socket, one per row (microseconds, request sent -> reply "
         "read)\n"
      << "# recorded " << when << " by: " << command << "\n"
      << "rtt_us\n";
    char buf[32];
    for (double v : rtt_us) {
      std::snprintf(buf, sizeof buf, "%.1f\n", v);
      f << buf;
    }
    f.close();
    if (!f || std::rename(tmp.c_str(), record.c_str()) != 0)
      throw pmc::runtime_failure("query: cannot write " + record);
  }
  const LatencySummary s = summarize_latencies(rtt_us);
  std::printf("queries=%ld errors=%ld p50_us=%.1f p99_us=%.1f p999_us=%.1f max_us=%.1f\n", count,
              errors, s.p50_us, s.p99_us, s.p999_us, s.max_us);
  return errors == 0 ? 0 : 1;
}

int run_query(pmc::cli::Args& args) {
  if (args.positionals().size() != 1) throw pmc::bad_input("query: give the tracker's ADDR:PORT");
  const Endpoint server = parse_endpoint(args.positionals()[0], "query");
  const long count = args.get_int("--count", 0);
  const bool stats = args.flag("--stats");
  const double timeout_s = args.get_double("--timeout-ms", 1000.0) * 1e-3;
  const double interval_s = args.get_double("--interval-ms", 0.0) * 1e-3;
  const std::string record = args.get_or("--record-delays", "");
  const std::string version_text = args.get_or("--version", "1");
  args.finish();
  if (version_text != "1" && version_text != "2") {
    throw pmc::bad_input("query: --version=" + version_text +
                         " is not a protocol version (expected 1 or 2)");
  }
  const uint8_t version = version_text == "2" ? protocol::kVersion2 : protocol::kVersion;
  if (!(interval_s >= 0.0 && interval_s <= 10.0))
    throw pmc::bad_input("query: --interval-ms must be in [0, 10000]");
  if ((interval_s > 0 || !record.empty()) && count == 0)
    throw pmc::bad_input("query: --interval-ms and --record-delays need --count N");
  if (count < 0) throw pmc::bad_input("query: --count=" + std::to_string(count) + " must be >= 0");
  if (!(timeout_s > 0.0)) throw pmc::bad_input("query: --timeout-ms must be > 0");
  std::signal(SIGPIPE, SIG_IGN);
  QueryClient client(server);
  if (!client.connect(timeout_s))
    throw pmc::runtime_failure("query: cannot connect to " + format_endpoint(server));
  if (stats) return run_stats(client, timeout_s, version);
  if (count > 0) {
    std::string command =
        "pmcsim query " + args.positionals()[0] + " --count " + std::to_string(count);
    if (interval_s > 0) command += " --interval-ms " + args.get_or("--interval-ms", "");
    if (!record.empty()) command += " --record-delays " + record;
    if (version != protocol::kVersion) command += " --version " + version_text;
    return run_count(client, count, timeout_s, interval_s, record, command, version);
  }
  const auto r = client.query(timeout_s, version);
  if (!r) throw pmc::runtime_failure("query: no reply from " + format_endpoint(server));
  if (protocol::is_error(r->status)) {
    throw pmc::runtime_failure(std::string("query: server answered ") +
                               protocol::response_status_name(r->status));
  }
  print_reply(*r);
  if (version == protocol::kVersion2) print_reply_v2(*r);
  return 0;
}

}  // namespace

PMC_REGISTER_COMMAND(
    "query", "query a running tracker",
    "usage: pmcsim query ADDR:PORT [--count N [--interval-ms X] [--record-delays FILE]] "
    "[--stats]\n"
    "                    [--timeout-ms 1000] [--version 1|2]\n"
    "  prints status=OK|STALE|NO_DATA q=W,X,Y,Z angle_deg=A axis=X,Y,Z age_us=N\n"
    "  (q as stored, w first; angle in [0,180] from |w|; no q with NO_DATA)\n"
    "  --count N   N queries back to back, then queries=N errors=E p50_us= "
    "p99_us= p999_us= max_us=\n"
    "  --interval-ms X  the N queries leave on an absolute grid of period X (as "
    "the TR loop's)\n"
    "  --record-delays FILE  one round trip per row (rtt_us), the command in its "
    "header\n"
    "              (the virtual clock's delay file: docs/realtime.md)\n"
    "  --stats     the server's counters\n"
    "  --version 2 protocol version 2: a second line translation_mm=X,Y,Z translation_valid=0|1\n"
    "              rate_rad_s=X,Y,Z rate_valid=0|1 scan0_device_time_us=N "
    "scan0_server_time_us=N\n"
    "              scan0_valid=0|1 (docs/tracker-protocol.md)",
    {"--stats"}, run_query);
