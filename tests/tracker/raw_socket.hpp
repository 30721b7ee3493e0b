#pragma once
// Test helper: plain blocking loopback sockets for misbehaving clients.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstdint>
#include <vector>

namespace pmc::tracker::test_support {

inline int connect_loopback(uint16_t port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(port);
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    ::close(fd);
    return -1;
  }
  return fd;
}

inline bool send_all(int fd, const void* data, std::size_t n) {
  return ::send(fd, data, n, MSG_NOSIGNAL) == static_cast<ssize_t>(n);
}

// Reads until n bytes, EOF or timeout; returns what arrived. *eof tells whether the peer closed.
inline std::vector<uint8_t> recv_upto(int fd, std::size_t n, int timeout_ms, bool* eof = nullptr) {
  std::vector<uint8_t> out;
  if (eof) *eof = false;
  while (out.size() < n) {
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, timeout_ms) <= 0) break;
    uint8_t buf[512];
    const ssize_t r = ::recv(fd, buf, std::min(sizeof buf, n - out.size()), 0);
    if (r <= 0) {
      if (eof) *eof = true;
      break;
    }
    out.insert(out.end(), buf, buf + r);
  }
  return out;
}

}  // namespace pmc::tracker::test_support
