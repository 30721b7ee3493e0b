#pragma once
// Test helper: a TrackerService running on its own thread for the helper's lifetime.
#include <chrono>
#include <thread>

#include "pmc/tracker/service.hpp"

namespace pmc::tracker::test_support {

// A service running on its own thread for the test's lifetime.
class RunningService {
 public:
  explicit RunningService(TrackerSettings s)
      : service_([&] {
          s.handle_signals = false;
          return s;
        }()) {
    thread_ = std::thread([this] { service_.run(); });
  }
  ~RunningService() {
    service_.stop();
    thread_.join();
  }
  TrackerService& service() { return service_; }
  uint16_t port() const { return service_.listen_endpoint().port; }
  Endpoint endpoint() const { return service_.listen_endpoint(); }

 private:
  TrackerService service_;
  std::thread thread_;
};

// Polls until pred() or ~10 s; behaviour, not speed: the bound only keeps a broken build from
// hanging.
template <typename Pred>
bool eventually(Pred pred) {
  for (int i = 0; i < 1000; ++i) {
    if (pred()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return false;
}

}  // namespace pmc::tracker::test_support
