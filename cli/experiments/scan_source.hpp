#pragma once
// `pmcsim scan`'s orientation source: none | truth | FILE.csv | tracker (virtual or real-time
// clock), with the scanner geometry the device and the engine share.
#include <Eigen/Geometry>
#include <atomic>
#include <memory>
#include <optional>
#include <string>

#include "pmc/loop/closed_loop.hpp"
#include "pmc/loop/realtime_tracker.hpp"
#include "pmc/loop/scan_log.hpp"

namespace pmc::experiments {

struct SourceRequest {
  std::string correction = "truth";    // none | truth | tracker | FILE.csv
  std::string clock = "virtual";       // virtual | realtime
  std::string tracker_endpoint;        // realtime only
  std::optional<double> epoch_unix_s;  // realtime only
  std::string imperfections = "all";   // virtual device profile
  std::string miss_policy = "hold";
  double query_offset_ms = 0;
  std::uint64_t seed = 1;
  const std::atomic<bool>* cancel = nullptr;  // realtime: stops the TR loop (SIGINT)
  board::TrackerKindOptions kind;             // virtual: the device's kind and its flags
  std::string packet = "paper";               // virtual vectorient device: paper | extended | pose
  loop::Prediction predict = loop::Prediction::kNone;  // --predict
  loop::RejectionGate gate;                            // --reject-deg, --reject-mm
  std::optional<double> device_latency_ms;             // realtime: the device's nominal latency
  // --frame FRAME.txt: the source's G becomes X·G·Xᵀ and its FOV shift X·Δ (loop/frame_source.hpp).
  std::optional<Eigen::Quaterniond> frame;
};

struct SourceChoice {
  std::unique_ptr<seqsim::OrientationSource> source;
  loop::VirtualTrackerSource* virtual_tracker = nullptr;
  loop::RealtimeTrackerSource* realtime_tracker = nullptr;
  std::string status = "TRUTH";
  phantoms::ScannerGeometry scanner;
  const std::vector<loop::TrRecord>* records() const;
};

SourceChoice make_scan_source(const SourceRequest& req, const seqsim::Protocol& protocol,
                              const phantoms::Trajectory& motion,
                              const phantoms::ScannerGeometry& scanner);

}  // namespace pmc::experiments
