#include "bench_tracker_net.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cstring>

#include "pmc/tracker/protocol.hpp"

namespace pmc::bench {
namespace {

bool read_exact(int fd, uint8_t* p, std::size_t n) {
  std::size_t got = 0;
  while (got < n) {
    const ssize_t r = ::recv(fd, p + got, n - got, 0);
    if (r <= 0) return false;
    got += static_cast<std::size_t>(r);
  }
  return true;
}

double now_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

}  // namespace

EchoServer::EchoServer(std::size_t reply_bytes) : reply_bytes_(reply_bytes) {
  listen_fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ::bind(listen_fd_, reinterpret_cast<sockaddr*>(&a), sizeof a);
  ::listen(listen_fd_, 64);
  socklen_t len = sizeof a;
  ::getsockname(listen_fd_, reinterpret_cast<sockaddr*>(&a), &len);
  port_ = ntohs(a.sin_port);
  accept_thread_ = std::thread([this] {
    while (!stop_) {
      const int fd = ::accept(listen_fd_, nullptr, nullptr);
      if (fd < 0) continue;
      const int one = 1;
      ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
      workers_.emplace_back([fd, n = reply_bytes_] {
        uint8_t in[16];
        uint8_t out[128] = {};
        while (read_exact(fd, in, 16)) {
          std::memcpy(out, in, 16);
          if (::send(fd, out, n, MSG_NOSIGNAL) != static_cast<ssize_t>(n)) break;
        }
        ::close(fd);
      });
    }
  });
}

EchoServer::~EchoServer() {
  stop_ = true;
  ::shutdown(listen_fd_, SHUT_RDWR);
  ::close(listen_fd_);
  accept_thread_.join();
  for (auto& w : workers_) w.join();  // clients have closed their ends by now
}

int connect_nodelay(uint16_t port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(port);
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    ::close(fd);
    return -1;
  }
  const int one = 1;
  ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
  return fd;
}

bool round_trip(int fd, const uint8_t* request, uint8_t* reply, std::size_t reply_bytes) {
  return reply_bytes <= 128 && ::send(fd, request, 16, MSG_NOSIGNAL) == 16 &&
         read_exact(fd, reply, reply_bytes);
}

LoadResult run_load(uint16_t port, int clients, int per_client, const uint8_t* request,
                    bool (*check)(const uint8_t* reply), std::size_t reply_bytes) {
  std::vector<std::vector<double>> samples(static_cast<std::size_t>(clients));
  std::atomic<long> errors{0};
  std::vector<std::thread> threads;
  const double t0 = now_s();
  for (int c = 0; c < clients; ++c) {
    threads.emplace_back([&, c] {
      const int fd = connect_nodelay(port);
      auto& s = samples[static_cast<std::size_t>(c)];
      s.reserve(static_cast<std::size_t>(per_client));
      uint8_t reply[128];
      for (int i = 0; i < per_client && fd >= 0; ++i) {
        const double a = now_s();
        const bool ok = round_trip(fd, request, reply, reply_bytes);
        const double b = now_s();
        if (!ok || !check(reply)) {
          ++errors;
          if (!ok) break;
          continue;
        }
        s.push_back((b - a) * 1e6);
      }
      if (fd >= 0) ::close(fd);
    });
  }
  for (auto& t : threads) t.join();
  LoadResult r;
  r.elapsed_s = now_s() - t0;
  r.errors = errors;
  for (auto& s : samples) r.rtt_us.insert(r.rtt_us.end(), s.begin(), s.end());
  return r;
}

Abuser::Abuser(uint16_t port, int max_open) : port_(port), max_open_(max_open) {
  for (int kind = 0; kind < 4; ++kind) threads_.emplace_back([this, kind] { loop(kind); });
}

Abuser::~Abuser() {
  stop_ = true;
  for (auto& t : threads_) t.join();
}

// kind 0: open and abandon (up to max_open held, then recycled); 1: junk; 2: bad version and
// wrong sizes; 3: one byte per 50 ms.
void Abuser::loop(int kind) {
  std::vector<int> held;
  uint8_t req[16];
  namespace pr = pmc::tracker::protocol;
  pr::encode_request(pr::Request{7, pr::RequestType::kOrientation, 1}, req);
  while (!stop_) {
    const int fd = connect_nodelay(port_);
    if (fd < 0) continue;
    ++actions_;
    if (kind == 0) {
      held.push_back(fd);
      if (static_cast<int>(held.size()) >= max_open_) {
        for (int h : held) ::close(h);
        held.clear();
      }
      ::poll(nullptr, 0, 1);
      continue;
    }
    if (kind == 1) {
      uint8_t junk[512];
      for (std::size_t i = 0; i < sizeof junk; ++i)
        junk[i] = static_cast<uint8_t>(i * 37 + actions_);
      ::send(fd, junk, sizeof junk, MSG_NOSIGNAL);
    } else if (kind == 2) {
      ::send(fd, req, (actions_ % 2) ? 16 : 11, MSG_NOSIGNAL);
    } else {
      for (int i = 0; i < 16 && !stop_; ++i) {
        ::send(fd, req + i, 1, MSG_NOSIGNAL);
        ::poll(nullptr, 0, 50);
      }
    }
    uint8_t sink[64];
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, 5) > 0) (void)::recv(fd, sink, sizeof sink, MSG_DONTWAIT);
    ::close(fd);
    ::poll(nullptr, 0, 1);  // abuse, not a flood: about a thousand connections per second per kind
  }
  for (int h : held) ::close(h);
}

}  // namespace pmc::bench
