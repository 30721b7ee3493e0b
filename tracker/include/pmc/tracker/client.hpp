#pragma once
// Blocking query client for the sequence simulator and `pmcsim query`: connect, query with a
// deadline, reconnect. Plain POSIX sockets (no Asio), one connection, not thread-safe.
#include <cstdint>
#include <optional>
#include <vector>

#include "pmc/tracker/endpoint.hpp"
#include "pmc/tracker/protocol.hpp"

namespace pmc::tracker {

class QueryClient {
 public:
  explicit QueryClient(Endpoint server);
  ~QueryClient();
  QueryClient(const QueryClient&) = delete;
  QueryClient& operator=(const QueryClient&) = delete;

  // (Re)connects within timeout_s; false if the server is not reachable (no throw).
  bool connect(double timeout_s);
  bool connected() const { return fd_ >= 0; }
  void disconnect();

  // One orientation query answered within timeout_s (connecting first if needed). nullopt when the
  // deadline passes or the link fails; the connection is then dropped and the next call reconnects.
  // version: protocol::kVersion (48-byte reply) or kVersion2 (88 bytes: translation, rate and the
  // scan-time epoch decoded into the Response too).
  std::optional<protocol::Response> query(double timeout_s, uint8_t version = protocol::kVersion);
  std::optional<protocol::StatsCounters> stats(double timeout_s,
                                               uint8_t version = protocol::kVersion);

  // Split form, for a loop that sends at one moment and collects at another. send_query() returns
  // the request id (nullopt if not connected or the send failed); receive() waits until the reply
  // with that id arrives or timeout_s passes, discarding replies to older requests (of either
  // version: each reply's size follows from its header).
  std::optional<uint32_t> send_query(uint8_t version = protocol::kVersion);
  std::optional<protocol::Response> receive(uint32_t request_id, double timeout_s);

  // Reply bytes received and not yet read (FIONREAD); 0 when not connected. Lets a loop check that
  // whole replies are there before receive(), which drops the connection when they are not.
  std::size_t bytes_available() const;

  uint64_t connects() const { return connects_; }  // successful connects so far (reconnects + 1)

 private:
  bool send_request(protocol::RequestType type, uint32_t id, uint8_t version);
  bool read_exact(uint8_t* out, std::size_t n, double deadline_s);

  Endpoint server_;
  int fd_ = -1;
  uint32_t next_id_ = 1;
  uint64_t connects_ = 0;
};

// Axis-angle of a (not necessarily unit) quaternion, w first: angle in [0, 180] from |w|; axis the
// unit vector part with the sign that goes with |w| (0,0,0 when the angle is 0).
struct AxisAngle {
  double angle_deg = 0.0;
  double axis[3] = {0.0, 0.0, 0.0};
};
AxisAngle axis_angle_deg(const float q_wxyz[4]);

struct LatencySummary {
  double p50_us = 0.0, p99_us = 0.0, p999_us = 0.0, max_us = 0.0;
};
// Nearest-rank percentiles; all zero for an empty sample.
LatencySummary summarize_latencies(std::vector<double> samples_us);

}  // namespace pmc::tracker
