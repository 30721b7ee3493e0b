#include "pmc/loop/closed_loop.hpp"

#include <algorithm>

namespace pmc::loop {

double vectorient_latency_s(const board::DeviceConfig& device) {
  const board::GyroPhysics& gyro = device.board.gyro;
  return (gyro.lpf_delay ? gyro.lpf_delay_ms * 1e-3 : 0.0) + device.filter_time_s +
         double(board::packet_bytes(device.packet)) * 10.0 / device.baud;
}

std::unique_ptr<VirtualTrackerSource> make_virtual_tracker(const seqsim::Protocol& protocol,
                                                           const phantoms::Trajectory& motion,
                                                           const phantoms::ScannerGeometry& scanner,
                                                           ClosedLoopConfig config) {
  const double tr_s = protocol.tr_ms * 1e-3;
  config.device.scan = board::ScanActivity{tr_s, 0.0, protocol.scan_duration_s()};
  config.tracker.tr_s = tr_s;
  std::shared_ptr<board::PacketSource> device;
  // The device's nominal sample → receipt latency (the predictor's model input): the VectOrient
  // device's, or a pose tracker's latency and wire time; and the host's.
  const double host_s = config.tracker.link.host_latency_ms * 1e-3;
  if (config.kind == board::TrackerKind::kVectorient) {
    device = std::make_shared<board::DeviceEmulator>(config.device, motion, scanner);
    config.tracker.device_latency_s = vectorient_latency_s(config.device) + host_s;
  } else {
    device = std::make_shared<board::PoseTracker>(config.pose, motion);
    config.tracker.six_dof = true;
    config.tracker.device_latency_s = config.pose.latency_s +
                                      double(firmware::kPosePacketBytes) * 10.0 / config.pose.baud +
                                      host_s;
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
