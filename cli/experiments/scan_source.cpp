#include "scan_source.hpp"

#include "pmc/core/error.hpp"
#include "pmc/loop/frame_source.hpp"
#include "pmc/tracker/endpoint.hpp"

namespace pmc::experiments {

const std::vector<loop::TrRecord>* SourceChoice::records() const {
  if (virtual_tracker) return &virtual_tracker->records();
  if (realtime_tracker) return &realtime_tracker->records();
  return nullptr;
}

namespace {

SourceChoice make_unframed_source(const SourceRequest& req, const seqsim::Protocol& protocol,
                                  const phantoms::Trajectory& motion,
                                  const phantoms::ScannerGeometry& scanner) {
  SourceChoice c;
  if (req.clock != "virtual" && req.clock != "realtime")
    throw bad_input("scan: --clock=" + req.clock + " must be virtual or realtime");
  const loop::MissPolicy policy = loop::parse_miss_policy(req.miss_policy);
  if (!(req.query_offset_ms >= 0 && req.query_offset_ms < protocol.tr_ms))
    throw bad_input("scan: --query-offset-ms=" + std::to_string(req.query_offset_ms) +
                    " must be in [0, tr_ms=" + std::to_string(protocol.tr_ms) + ")");
  if (req.correction != "tracker") {
    if (req.clock == "realtime")
      throw bad_input("scan: --clock realtime needs --correction tracker");
    if (req.kind.pose_kind())
      throw bad_input(std::string("scan: --kind ") + board::tracker_kind_name(req.kind.kind) +
                      " needs --correction tracker");
    if (req.predict != loop::Prediction::kNone || req.gate.enabled())
      throw bad_input("scan: --predict, --reject-deg and --reject-mm need --correction tracker");
    req.kind.check();
    c.scanner = scanner;
    c.source = seqsim::make_orientation_source(req.correction, motion,
                                               seqsim::tr_timing(protocol, 0).t_echo_s);
    c.status = req.correction == "none" ? "NONE" : req.correction == "truth" ? "TRUTH" : "FILE";
    return c;
  }
  if (req.clock == "realtime") {
    if (req.tracker_endpoint.empty())
      throw bad_input("scan: --clock realtime needs --tracker ADDR:PORT");
    if (req.kind.pose_kind())
      throw bad_input(
          "scan: --kind is the virtual loop's device; with --clock realtime the tracker's device "
          "is whatever `pmcsim device --kind` runs");
    req.kind.check();
    loop::RealtimeSettings s;
    s.policy = policy;
    s.query_offset_ms = req.query_offset_ms;
    s.tr_s = protocol.tr_ms * 1e-3;
    s.epoch_unix_s = req.epoch_unix_s;
    s.epoch_from_tracker = !req.epoch_unix_s;  // one clock: the device's, through the tracker
    s.cancel = req.cancel;
    s.predict = req.predict;
    s.gate = req.gate;
    s.device_latency_ms = req.device_latency_ms;
    auto src = std::make_unique<loop::RealtimeTrackerSource>(
        tracker::parse_endpoint(req.tracker_endpoint, "--tracker"), s);
    c.realtime_tracker = src.get();
    c.source = std::move(src);
    c.scanner = scanner;
    return c;
  }
  loop::ClosedLoopConfig cfg;
  cfg.device =
      board::DeviceConfig::defaults(board::parse_imperfections(req.imperfections), req.seed);
  cfg.device.packet = board::parse_packet_format(req.packet);
  if (req.kind.pose_kind() && cfg.device.packet != board::PacketFormat::kPose)
    throw bad_input(std::string("scan: --kind ") + board::tracker_kind_name(req.kind.kind) +
                    " sends pose packets: --packet must be pose");
  cfg.tracker.policy = policy;
  cfg.tracker.query_offset_ms = req.query_offset_ms;
  cfg.tracker.seed = req.seed;
  cfg.kind = req.kind.kind;
  req.gate.validate();
  cfg.tracker.predict = req.predict;
  cfg.tracker.gate = req.gate;
  if (req.device_latency_ms)
    throw bad_input(
        "scan: --device-latency-ms is for --clock realtime (the virtual device's is its own)");
  if (req.kind.pose_kind())
    cfg.pose = req.kind.pose_config(req.seed, cfg.device.pre_roll_s);
  else
    req.kind.check();
  c.scanner = board::scanner_for_board(scanner, cfg.device.board.mech);
  auto src = loop::make_virtual_tracker(protocol, motion, c.scanner, cfg);
  c.virtual_tracker = src.get();
  c.source = std::move(src);
  return c;
}

}  // namespace

SourceChoice make_scan_source(const SourceRequest& req, const seqsim::Protocol& protocol,
                              const phantoms::Trajectory& motion,
                              const phantoms::ScannerGeometry& scanner) {
  SourceChoice c = make_unframed_source(req, protocol, motion, scanner);
  // The wrapper owns the source; the tracker pointers stay valid.
  if (req.frame) c.source = loop::with_frame(std::move(c.source), *req.frame);
  return c;
}

}  // namespace pmc::experiments
