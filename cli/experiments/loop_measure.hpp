#pragma once
// The closed loop measured with real processes (docs/reproduce.md, "The loop measured"):
// `pmcsim device --pty --realtime` → pty → `pmcsim tracker` ← a real-time TR loop
// (loop::RealtimeTrackerSource, in process, no engine) and a burst of back-to-back queries. What it
// reports is measured on this host in this run; it never feeds the virtual clock's model.
#include <map>
#include <string>

#include "pmc/tracker/client.hpp"

namespace pmc::experiments {

struct LoopMeasureOptions {
  std::string pmcsim_exe;  // the binary to start device and tracker from (this one by default)
  int trs = 1024;          // real-time TR loop length
  double tr_s = 0.0075;
  int burst_queries = 10000;
  std::uint64_t seed = 1;
  double start_timeout_s = 20;  // for each process's first line and the first packet
};

struct LoopMeasurement {
  bool ok = false;
  std::string reason;  // why not, when !ok
  double configured_rate_hz = 0;
  double packets_per_s = 0;     // tracker's packets_good over the TR loop, host clock
  tracker::LatencySummary rtt;  // the burst's round trips
  int burst_queries = 0, burst_errors = 0;
  int trs = 0, misses = 0;
  double age_p50_ms = 0, age_max_ms = 0;
  double drift_max_ms = 0;
  double wall_s = 0;
};

LoopMeasurement measure_loop(const LoopMeasureOptions& o);
// The loop_* keys (each "not measured: REASON" when the measurement failed) and loop_setup.
void add_loop_summary(std::map<std::string, std::string>& summary, const LoopMeasureOptions& o,
                      const LoopMeasurement& m);
// This process's executable (/proc/self/exe).
std::string self_exe();

}  // namespace pmc::experiments
