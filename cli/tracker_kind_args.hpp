#pragma once
// The tracker kind's flags, read the same way by `pmcsim device` and `pmcsim scan`
// (docs/trackers.md).
#include <optional>
#include <string>

#include "command.hpp"
#include "pmc/board/pose_tracker.hpp"

namespace pmc::cli {

inline board::TrackerKindOptions read_tracker_kind(Args& a) {
  board::TrackerKindOptions o;
  o.kind = board::parse_tracker_kind(a.get_or("--kind", "vectorient"));
  auto opt = [&](const char* flag) -> std::optional<double> {
    if (!a.get(flag)) return std::nullopt;
    return a.get_double(flag, 0);
  };
  o.rate_hz = opt("--rate-hz");
  o.latency_ms = opt("--latency-ms");
  o.noise_mm = opt("--noise-mm");
  o.noise_deg = opt("--noise-deg");
  o.interval_s = opt("--interval-s");
  return o;
}

// The usage lines of those flags.
inline const char* tracker_kind_usage() {
  return "--kind vectorient|optical|navigator: the tracker (default vectorient, the paper's "
         "device;\n"
         "          optical: 6-DOF camera poses, --rate-hz 80 --latency-ms 15 --noise-mm 0.02\n"
         "          --noise-deg 0.02, marker occlusions, a cross-calibration error; navigator: a\n"
         "          6-DOF pose every --interval-s 0.5, --latency-ms 100 --noise-mm 0.15 "
         "--noise-deg\n"
         "          0.15; both send pose packets; defaults and their sources in "
         "docs/trackers.md).\n";
}

}  // namespace pmc::cli
