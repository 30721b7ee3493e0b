#include "core.hpp"

#include <cinttypes>

#include "pmc/tracker/endpoint.hpp"

namespace pmc::tracker::detail {

Core::Core(const TrackerSettings& settings)
    : settings_(settings),
      allow_(settings.allow, "--allow"),
      parser_(settings.source.format),
      store_(settings.stale_timeout_s) {
  if (settings.log_dir.empty()) return;
  packet_log_.emplace(
      settings.log_dir, "packets",
      "host_time_s,format,seq,device_time_us,qw,qx,qy,qz,ax,ay,az,gx,gy,gz,mx,my,mz",
      settings.log_max_bytes);
  query_log_.emplace(settings.log_dir, "queries",
                     "server_time_us,connection,request_id,status,age_us,packet_count",
                     settings.log_max_bytes);
}

void Core::ingest(const uint8_t* data, std::size_t size) {
  const double now_s = host_now_s();
  parser_.feed(data, size, now_s, [this](const ParsedPacket& p) {
    store_.update(p);
    if (!packet_log_ || !is_estimate(p.format)) return;  // the log holds estimates only
    const auto& d = p.data;
    packet_log_->line("%.6f,%s,%u,%" PRIu32 ",%.9g,%.9g,%.9g,%.9g,%d,%d,%d,%d,%d,%d,%d,%d,%d",
                      p.host_time_s, packet_format_name(p.format), static_cast<unsigned>(d.seq),
                      d.device_time_us, static_cast<double>(d.q_wxyz[0]),
                      static_cast<double>(d.q_wxyz[1]), static_cast<double>(d.q_wxyz[2]),
                      static_cast<double>(d.q_wxyz[3]), d.raw[0], d.raw[1], d.raw[2], d.raw[3],
                      d.raw[4], d.raw[5], d.raw[6], d.raw[7], d.raw[8]);
  });
}

void Core::log_query(uint64_t connection, uint32_t request_id, protocol::ResponseStatus status,
                     uint32_t age_us, uint64_t server_time_us) {
  if (!query_log_) return;
  query_log_->line("%" PRIu64 ",%" PRIu64 ",%" PRIu32 ",%s,%" PRIu32 ",%" PRIu64, server_time_us,
                   connection, request_id, protocol::response_status_name(status), age_us,
                   store_.packet_count());
}

protocol::StatsCounters Core::stats() const {
  const ParserCounters& p = parser_.counters();
  protocol::StatsCounters s;
  s.packets_good = p.good;
  s.packets_rejected = p.rejected;
  s.resync_bytes = p.resync_bytes;
  s.packets_lost = p.lost;
  s.bytes_in = p.bytes;
  s.queries_answered = server_.queries_answered;
  s.requests_bad = server_.requests_bad;
  s.connections_accepted = server_.connections_accepted;
  s.connections_timed_out = server_.connections_timed_out;
  s.connections_open = server_.connections_open;
  return s;
}

void Core::flush_logs() {
  if (packet_log_) packet_log_->flush();
  if (query_log_) query_log_->flush();
}

void Core::close_logs() {
  if (packet_log_) packet_log_->close();
  if (query_log_) query_log_->close();
}

}  // namespace pmc::tracker::detail
