#pragma once
// "ADDR:PORT" endpoints and the host clock shared by server and client.
#include <chrono>
#include <cstdint>
#include <string>

namespace pmc::tracker {

struct Endpoint {
  std::string host;   // numeric IPv4/IPv6 address or a name ("localhost")
  uint16_t port = 0;  // 0 = let the system pick (servers only)
};

// Parses "ADDR:PORT" or "[IPV6]:PORT"; throws pmc::Error (bad input) naming `what` and the text.
Endpoint parse_endpoint(const std::string& text, const std::string& what);
std::string format_endpoint(const Endpoint& endpoint);

// Host time: CLOCK_MONOTONIC (std::chrono::steady_clock on Linux), the clock of server_time_us.
inline double host_now_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}
inline uint64_t host_now_us() {
  return static_cast<uint64_t>(std::chrono::duration_cast<std::chrono::microseconds>(
                                   std::chrono::steady_clock::now().time_since_epoch())
                                   .count());
}

}  // namespace pmc::tracker
