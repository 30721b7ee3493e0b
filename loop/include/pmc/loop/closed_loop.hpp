#pragma once
// Wiring of the virtual closed loop: the device of the tracker kind — the emulator (VectOrient
// firmware on the virtual board) or a pose tracker (optical, navigator) — feeding the virtual
// tracker source, both on the scan's clock, with the scanner geometry shared with the imaging
// engine (so B0 and gravity tilts are the same for the device and the physics).
#include <memory>

#include "pmc/board/emulator.hpp"
#include "pmc/board/pose_tracker.hpp"
#include "pmc/loop/virtual_tracker.hpp"
#include "pmc/phantoms/motion.hpp"
#include "pmc/phantoms/scanner.hpp"
#include "pmc/seqsim/protocol.hpp"

namespace pmc::loop {

struct ClosedLoopConfig {
  board::TrackerKind kind = board::TrackerKind::kVectorient;
  board::DeviceConfig device = board::DeviceConfig::defaults(board::Imperfections::kAll);
  board::PoseTrackerConfig pose;  // optical / navigator (PoseTrackerConfig::defaults(kind))
  VirtualTrackerSettings tracker;
};

// The VectOrient device's nominal sample → receipt latency, the predictor's model input
// (docs/realtime.md, "Prediction and the rejection gate"): the gyro's low-pass delay (its
// datasheet's), the filter time and the packet's bytes on the wire, for the device's packet format.
double vectorient_latency_s(const board::DeviceConfig& device);

// The device's scan activity (vibration, gradient fields) and the first query's lead are set from
// the protocol. The emulator runs its pre-roll (start-up and calibration) when created.
std::unique_ptr<VirtualTrackerSource> make_virtual_tracker(const seqsim::Protocol& protocol,
                                                           const phantoms::Trajectory& motion,
                                                           const phantoms::ScannerGeometry& scanner,
                                                           ClosedLoopConfig config);

}  // namespace pmc::loop
