#include "pmc/tracker/client.hpp"

#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <string>

namespace pmc::tracker {
namespace {

int remaining_ms(double deadline_s) {
  const double left = deadline_s - host_now_s();
  return left <= 0.0 ? 0 : static_cast<int>(std::ceil(left * 1e3));
}

// Non-blocking connect to one resolved address, finished within the deadline.
int connect_one(const addrinfo* ai, double deadline_s) {
  const int fd =
      ::socket(ai->ai_family, ai->ai_socktype | SOCK_NONBLOCK | SOCK_CLOEXEC, ai->ai_protocol);
  if (fd < 0) return -1;
  if (::connect(fd, ai->ai_addr, ai->ai_addrlen) != 0 && errno != EINPROGRESS) {
    ::close(fd);
    return -1;
  }
  pollfd p{fd, POLLOUT, 0};
  int err = 0;
  socklen_t len = sizeof err;
  if (::poll(&p, 1, remaining_ms(deadline_s)) != 1 ||
      ::getsockopt(fd, SOL_SOCKET, SO_ERROR, &err, &len) != 0 || err != 0) {
    ::close(fd);
    return -1;
  }
  const int one = 1;
  ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
  return fd;
}

}  // namespace

QueryClient::QueryClient(Endpoint server) : server_(std::move(server)) {}
QueryClient::~QueryClient() { disconnect(); }

void QueryClient::disconnect() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

bool QueryClient::connect(double timeout_s) {
  disconnect();
  const double deadline_s = host_now_s() + timeout_s;
  addrinfo hints{};
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* list = nullptr;
  if (::getaddrinfo(server_.host.c_str(), std::to_string(server_.port).c_str(), &hints, &list) != 0)
    return false;
  for (const addrinfo* ai = list; ai != nullptr && fd_ < 0; ai = ai->ai_next)
    fd_ = connect_one(ai, deadline_s);
  ::freeaddrinfo(list);
  if (fd_ >= 0) ++connects_;
  return fd_ >= 0;
}

bool QueryClient::send_request(protocol::RequestType type, uint32_t id, uint8_t version) {
  uint8_t req[protocol::kRequestBytes];
  protocol::encode_request(protocol::Request{version, type, id}, req);
  const ssize_t n = ::send(fd_, req, sizeof req, MSG_NOSIGNAL);
  if (n == static_cast<ssize_t>(sizeof req)) return true;
  disconnect();  // 16 bytes into an idle socket's buffer either go whole or the link is broken
  return false;
}

bool QueryClient::read_exact(uint8_t* out, std::size_t n, double deadline_s) {
  std::size_t got = 0;
  while (got < n) {
    const ssize_t r = ::recv(fd_, out + got, n - got, 0);
    if (r > 0) {
      got += static_cast<std::size_t>(r);
      continue;
    }
    if (r == 0 || (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR)) return false;
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, remaining_ms(deadline_s)) <= 0) return false;
  }
  return true;
}

std::optional<uint32_t> QueryClient::send_query(uint8_t version) {
  if (fd_ < 0) return std::nullopt;
  const uint32_t id = next_id_++;
  if (!send_request(protocol::RequestType::kOrientation, id, version)) return std::nullopt;
  return id;
}

std::optional<protocol::Response> QueryClient::receive(uint32_t request_id, double timeout_s) {
  const double deadline_s = host_now_s() + timeout_s;
  while (fd_ >= 0) {
    uint8_t buf[protocol::kMaxResponseBytes];
    protocol::Response r;
    if (!read_exact(buf, protocol::kResponseBytes, deadline_s) ||
        !protocol::decode_response(buf, &r))
      break;
    const std::size_t total = protocol::response_bytes(r);
    if (total > protocol::kResponseBytes &&
        !read_exact(buf + protocol::kResponseBytes, total - protocol::kResponseBytes, deadline_s)) {
      break;
    }
    if (total == protocol::kResponseV2Bytes && !protocol::decode_response_v2(buf, &r)) break;
    if (r.request_id == request_id) return r;
    if (static_cast<int32_t>(request_id - r.request_id) < 0)
      break;  // a reply from the future: desync
  }
  disconnect();  // timed out or failed: a late reply must not be taken for the next one
  return std::nullopt;
}

std::size_t QueryClient::bytes_available() const {
  int n = 0;
  if (fd_ < 0 || ::ioctl(fd_, FIONREAD, &n) != 0 || n < 0) return 0;
  return static_cast<std::size_t>(n);
}

std::optional<protocol::Response> QueryClient::query(double timeout_s, uint8_t version) {
  const double deadline_s = host_now_s() + timeout_s;
  if (fd_ < 0 && !connect(timeout_s)) return std::nullopt;
  const auto id = send_query(version);
  if (!id) return std::nullopt;
  return receive(*id, std::max(0.0, deadline_s - host_now_s()));
}

std::optional<protocol::StatsCounters> QueryClient::stats(double timeout_s, uint8_t version) {
  const double deadline_s = host_now_s() + timeout_s;
  if (fd_ < 0 && !connect(timeout_s)) return std::nullopt;
  const uint32_t id = next_id_++;
  if (!send_request(protocol::RequestType::kStats, id, version)) return std::nullopt;
  uint8_t buf[protocol::kMaxResponseBytes];
  protocol::Response r;
  if (read_exact(buf, protocol::kResponseBytes, deadline_s) && protocol::decode_response(buf, &r) &&
      r.status == protocol::ResponseStatus::kStatsOk && r.request_id == id &&
      read_exact(buf + protocol::kResponseBytes,
                 protocol::kStatsResponseBytes - protocol::kResponseBytes, deadline_s)) {
    protocol::StatsCounters s;
    protocol::decode_stats(buf + protocol::kResponseBytes, &s);
    return s;
  }
  disconnect();
  return std::nullopt;
}

AxisAngle axis_angle_deg(const float q_wxyz[4]) {
  const double w = q_wxyz[0], x = q_wxyz[1], y = q_wxyz[2], z = q_wxyz[3];
  const double norm = std::sqrt(w * w + x * x + y * y + z * z);
  AxisAngle a;
  if (!(norm > 0.0)) return a;
  const double v = std::sqrt(x * x + y * y + z * z);
  a.angle_deg = 2.0 * std::atan2(v, std::fabs(w)) * 180.0 / M_PI;
  if (v == 0.0) return a;
  const double sign = w < 0.0 ? -1.0 : 1.0;
  a.axis[0] = sign * x / v;
  a.axis[1] = sign * y / v;
  a.axis[2] = sign * z / v;
  return a;
}

LatencySummary summarize_latencies(std::vector<double> s) {
  LatencySummary out;
  if (s.empty()) return out;
  std::sort(s.begin(), s.end());
  const auto rank = [&](double p) {
    const auto k = static_cast<std::size_t>(std::ceil(p * static_cast<double>(s.size())));
    return s[std::min(s.size() - 1, k == 0 ? 0 : k - 1)];
  };
  out.p50_us = rank(0.50);
  out.p99_us = rank(0.99);
  out.p999_us = rank(0.999);
  out.max_us = s.back();
  return out;
}

}  // namespace pmc::tracker
