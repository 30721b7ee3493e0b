#pragma once
// Wall and process-CPU time of an engine stage (EngineStats' pairs of counters), added on scope
// exit.
#include <time.h>

#include <chrono>

namespace pmc::seqsim::detail {

inline double process_cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

class Stage {
 public:
  Stage(double& wall, double& cpu)
      : wall_(wall), cpu_(cpu), t0_(Clock::now()), c0_(process_cpu_s()) {}
  ~Stage() {
    wall_ += std::chrono::duration<double>(Clock::now() - t0_).count();
    cpu_ += process_cpu_s() - c0_;
  }
  Stage(const Stage&) = delete;
  Stage& operator=(const Stage&) = delete;

 private:
  using Clock = std::chrono::steady_clock;
  double &wall_, &cpu_;
  Clock::time_point t0_;
  double c0_;
};

}  // namespace pmc::seqsim::detail
