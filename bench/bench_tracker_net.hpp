#pragma once
// Loopback helpers for bench_tracker: a minimal blocking echo server (the floor), blocking
// request/reply clients, and abusive clients (idle, junk, drip, flood).
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <thread>
#include <vector>

namespace pmc::bench {

// Thread-per-connection blocking server: reads 16 bytes, writes reply_bytes (48: the version-1
// reply's size; 88: version 2's), TCP_NODELAY. The floor.
class EchoServer {
 public:
  explicit EchoServer(std::size_t reply_bytes = 48);
  ~EchoServer();
  uint16_t port() const { return port_; }

 private:
  int listen_fd_ = -1;
  uint16_t port_ = 0;
  std::size_t reply_bytes_ = 48;
  std::atomic<bool> stop_{false};
  std::thread accept_thread_;
  std::vector<std::thread> workers_;
};

int connect_nodelay(uint16_t port);
// One blocking round trip: send 16 bytes, receive reply_bytes (at most 128). False on failure.
bool round_trip(int fd, const uint8_t* request, uint8_t* reply, std::size_t reply_bytes = 48);

struct LoadResult {
  std::vector<double> rtt_us;  // all clients' samples
  double elapsed_s = 0.0;
  long errors = 0;
};
// `clients` threads, each with its own connection, doing `per_client` round trips of `request`.
// check(reply) says whether a reply is correct (counted as an error otherwise).
// Each reply is reply_bytes long (48 or 88).
LoadResult run_load(uint16_t port, int clients, int per_client, const uint8_t* request,
                    bool (*check)(const uint8_t* reply), std::size_t reply_bytes = 48);

// Abuse until stop: connections opened and abandoned, junk, wrong sizes,
// bad versions, one byte per interval. Bounded: at most max_open abandoned connections held.
class Abuser {
 public:
  Abuser(uint16_t port, int max_open);
  ~Abuser();
  long actions() const { return actions_; }

 private:
  void loop(int kind);
  uint16_t port_;
  int max_open_;
  std::atomic<bool> stop_{false};
  std::atomic<long> actions_{0};
  std::vector<std::thread> threads_;
};

}  // namespace pmc::bench
