#include "pmc/loop/closed_loop.hpp"

#include <algorithm>

namespace pmc::loop {

std::unique_ptr<VirtualTrackerSource> make_virtual_tracker(const seqsim::Protocol& protocol,
                                                           const phantoms::Trajectory& motion,
                                                           const phantoms::ScannerGeometry& scanner,
                                                           ClosedLoopConfig config) {
  const double tr_s = protocol.tr_ms * 1e-3;
  config.device.scan = board::ScanActivity{tr_s, 0.0, protocol.scan_duration_s()};
  config.tracker.tr_s = tr_s;
  std::shared_ptr<board::PacketSource> device;
  if (config.kind == board::TrackerKind::kVectorient) {
    device = std::make_shared<board::DeviceEmulator>(config.device, motion, scanner);
  } else {
    device = std::make_shared<board::PoseTracker>(config.pose, motion);
    config.tracker.six_dof = true;
  }
  PacketProducer producer = [device]() {
    const board::EmittedPacket e = device->next();
    WirePacket w;
    w.t_sample_s = e.sample_time_s;
    w.t_sent_s = e.send_end_time_s;
    w.n_bytes = std::min(e.size, w.bytes.size());
    std::copy_n(e.bytes.begin(), w.n_bytes, w.bytes.begin());
    std::copy_n(e.data.q_wxyz, 4, w.q_wxyz.begin());
    return w;
  };
  return std::make_unique<VirtualTrackerSource>(std::move(producer), config.tracker);
}

}  // namespace pmc::loop
