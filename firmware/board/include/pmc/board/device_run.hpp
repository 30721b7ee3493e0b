#pragma once
// `pmcsim device` as a library call: emulator + pacing + sink + CSV log.
#include <cstdint>
#include <iosfwd>
#include <optional>
#include <string>

#include "pmc/board/emulator.hpp"
#include "pmc/board/pose_tracker.hpp"

namespace pmc::board {

struct DeviceRunOptions {
  std::string motion = "stationary";  // scenario name, "calibration" (tumble) or FILE.csv
  double duration_s = -1;             // scan seconds after scan time 0; < 0: motion's own / 30 s
  std::string pty_link;               // with use_pty
  bool use_pty = false;
  std::string tcp;        // ADDR:PORT
  std::string out;        // FILE
  bool realtime = false;  // file output paced too
  PacketFormat packet = PacketFormat::kPaper;
  Imperfections imperfections = Imperfections::kAll;
  double scan_tr_ms = 7.5;
  double scan_s = -1;  // < 0: the whole duration
  double pre_roll_s = 5;
  std::uint64_t seed = 1;
  std::string log;          // CSV, first nine columns fixed
  std::string calibration;  // file from `pmcsim calibrate`; empty: in-process run
  // The tracker kind (vectorient: the emulator above; optical, navigator: a PoseTracker, which
  // sends pose packets and takes neither imperfections nor a calibration).
  TrackerKindOptions kind;
  // The sensor-to-scanner frame X (`pmcsim calibrate-frame`, docs/frame-calibration.md): every
  // packet carries X·q̂ (and a pose kind's X·t̂, X·ω) instead, so that relative rotations are
  // X·B·Xᵀ. Unset: the packets as the device computes them.
  std::optional<Eigen::Quaterniond> frame;
};

struct DeviceRunSummary {
  std::uint64_t packets = 0;
  std::uint64_t dropped = 0;
  double wall_s = 0;
  double simulated_s = 0;
};

// Trajectory for a motion option (throws pmc::Error for unknown names / bad files).
phantoms::Trajectory motion_for(const std::string& motion, double duration_s, std::uint64_t seed);
// Writes the stdout contract lines (pty=..., epoch_unix_s=...) to `out`, flushed.
DeviceRunSummary run_device(const DeviceRunOptions& options, std::ostream& out);

}  // namespace pmc::board
