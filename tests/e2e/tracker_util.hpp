#pragma once
// Tracker fault tests' support: packet streams with known damage, a running `pmcsim tracker`,
// and a lookup from a served quaternion back to the packet it came from.
#include <array>
#include <cstring>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "child_process.hpp"
#include "e2e_util.hpp"
#include "pmc/tracker/client.hpp"
#include "stream_maker.hpp"

namespace pmc::e2e {

using QBits = std::array<uint32_t, 4>;

inline QBits q_bits(const float q[4]) {
  QBits b;
  std::memcpy(b.data(), q, sizeof b);
  return b;
}

// n extended packets (seq 0..n-1 < 6000, so sequence bytes never form a sync) whose bytes are
// hit independently with probability byte_error_rate (XOR with a nonzero byte); the last packet is
// always left intact so no partial packet stays pending at the end.
struct DamagedStream {
  std::string bytes;
  std::vector<bool> clean;     // per packet: no byte changed
  std::map<QBits, int> index;  // q bits -> packet index
  int corrupted_bytes = 0;
};

inline DamagedStream damaged_extended_stream(int n, double byte_error_rate, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  DamagedStream s;
  for (int i = 0; i < n; ++i) {
    auto m = tracker::test_support::make_packet(rng, true, static_cast<uint16_t>(i));
    bool clean = true;
    for (auto& b : m.bytes) {
      if (i + 1 < n && u(rng) < byte_error_rate) {
        b ^= static_cast<uint8_t>(1 + rng() % 255);
        clean = false;
        ++s.corrupted_bytes;
      }
    }
    s.clean.push_back(clean);
    s.index.emplace(q_bits(m.data.q_wxyz), i);
    s.bytes.append(reinterpret_cast<const char*>(m.bytes.data()), m.bytes.size());
  }
  return s;
}

// `pmcsim tracker ARGS... --listen ...`, up once it printed listening=ADDR:PORT.
struct RunningTracker {
  explicit RunningTracker(std::vector<std::string> args, const std::string& listen = "127.0.0.1:0")
      : proc(with_listen(std::move(args), listen)) {
    const auto line = proc.read_line(60.0);
    if (line && line->rfind("listening=", 0) == 0) endpoint = line->substr(10);
  }
  static std::vector<std::string> with_listen(std::vector<std::string> args,
                                              const std::string& listen) {
    args.insert(args.begin(), {PMCSIM_EXE, "tracker"});
    args.insert(args.end(), {"--listen", listen});
    return args;
  }
  tracker::Endpoint ep() const { return tracker::parse_endpoint(endpoint, "test"); }
  std::string port() const { return endpoint.substr(endpoint.rfind(':') + 1); }
  tracker::test_support::ChildProcess proc;
  std::string endpoint;
};

inline bool served(tracker::protocol::ResponseStatus s) {
  return s == tracker::protocol::ResponseStatus::kOk ||
         s == tracker::protocol::ResponseStatus::kStale;
}

}  // namespace pmc::e2e
