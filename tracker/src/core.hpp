#pragma once
// State shared by the ingest sources and the query sessions of one TrackerService. Lives on the
// service's single I/O thread; nothing here is synchronised.
#include <utility>  // before Asio: Boost 1.74 awaitable.hpp uses std::exchange without it

#include <boost/asio.hpp>
#include <memory>
#include <optional>

#include "csv_log.hpp"
#include "pmc/tracker/parser.hpp"
#include "pmc/tracker/protocol.hpp"
#include "pmc/tracker/service.hpp"
#include "pmc/tracker/store.hpp"

namespace pmc::tracker::detail {

namespace asio = boost::asio;

struct ServerCounters {
  uint64_t queries_answered = 0;
  uint64_t requests_bad = 0;
  uint64_t connections_accepted = 0;
  uint64_t connections_timed_out = 0;
  uint64_t connections_open = 0;
  uint64_t connections_refused = 0;  // peer not in the allow-list (not on the wire: internal)
};

class Core {
 public:
  explicit Core(const TrackerSettings& settings);

  // Bytes from the source, received now: parsed, stored and logged.
  void ingest(const uint8_t* data, std::size_t size);
  // Source restarted (reconnect, reopen): drop fragments.
  void source_restarted() { parser_.discard_pending(); }
  void log_query(uint64_t connection, uint32_t request_id, protocol::ResponseStatus status,
                 uint32_t age_us, uint64_t server_time_us);
  protocol::StatsCounters stats() const;
  void flush_logs();
  void close_logs();

  const EstimateStore& store() const { return store_; }
  ServerCounters& server_counters() { return server_; }
  const TrackerSettings& settings() const { return settings_; }
  const AllowList& allow() const { return allow_; }

 private:
  TrackerSettings settings_;
  AllowList allow_;
  StreamParser parser_;
  EstimateStore store_;
  ServerCounters server_;
  std::optional<BoundedCsvLog> packet_log_;
  std::optional<BoundedCsvLog> query_log_;
};

// An ingest source: started once, runs on the io_context until the context stops.
class Source {
 public:
  virtual ~Source() = default;
  virtual void start() = 0;
};
std::unique_ptr<Source> make_source(asio::io_context& io, Core& core, const SourceSettings& s);
// Opens and configures a serial port or pty (raw 8N1 at baud); throws pmc::Error on failure.
int open_serial(const std::string& path, int baud);

// Accepts query connections and serves them.
class QueryServer {
 public:
  virtual ~QueryServer() = default;
  virtual Endpoint endpoint() const = 0;
  virtual void start() = 0;
};
std::unique_ptr<QueryServer> make_query_server(asio::io_context& io, Core& core);

}  // namespace pmc::tracker::detail
