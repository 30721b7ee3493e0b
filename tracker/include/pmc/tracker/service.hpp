#pragma once
// The tracker server: one ingest source -> parser -> store, and the TCP query server, all on one
// Boost.Asio I/O thread (so the store needs no lock). Asio stays behind the pimpl.
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "pmc/tracker/allow_list.hpp"
#include "pmc/tracker/endpoint.hpp"
#include "pmc/tracker/parser.hpp"
#include "pmc/tracker/protocol.hpp"

namespace pmc::tracker {

enum class SourceKind { kSerial, kDeviceTcp, kReplay, kNone };

struct SourceSettings {
  SourceKind kind = SourceKind::kNone;  // kNone: no ingest (benchmarks feed the store themselves)
  std::string path;                     // serial device or replay file
  Endpoint device;                      // kDeviceTcp
  int baud = 460800;                    // kSerial: 8N1 at this rate
  bool fast = false;                    // kReplay: whole file at start instead of 300 packets/s
  double replay_rate_hz = 300.0;
  PacketFormat format = PacketFormat::kAuto;
  double reconnect_interval_s = 0.2;  // serial reopen / device TCP reconnect
};

struct TrackerSettings {
  SourceSettings source;
  Endpoint listen{"127.0.0.1", 0};
  // Peers served (addresses or CIDR prefixes, AllowList); any other connection is closed at accept.
  std::vector<std::string> allow = kLoopbackOnly;
  double stale_timeout_s = kDefaultStaleTimeout_s;
  double idle_timeout_s =
      2.0;              // a connection without a complete valid request for this long is closed
  std::string log_dir;  // empty: no logs
  std::size_t log_max_bytes = 64u << 20;
  bool handle_signals = true;  // SIGINT/SIGTERM stop run()
};

class TrackerService {
 public:
  // Opens the source and binds the listener; throws pmc::Error (bad input or runtime).
  explicit TrackerService(const TrackerSettings& settings);
  ~TrackerService();
  TrackerService(const TrackerService&) = delete;
  TrackerService& operator=(const TrackerService&) = delete;

  Endpoint listen_endpoint() const;  // with the real port when 0 was asked for
  // Serves until stop() or a signal; logs are flushed and closed before it returns.
  void run();
  void stop();  // thread-safe
  // Counters as a stats request returns them. Call from the I/O thread or after run() returned.
  protocol::StatsCounters stats() const;
  // For benchmarks and tests: inject bytes as if read from the source (thread-safe, posted).
  void inject(const uint8_t* data, std::size_t size);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace pmc::tracker
