#include "pmc/board/device_run.hpp"

#include <chrono>
#include <ostream>
#include <thread>

#include "device_log.hpp"
#include "pmc/board/device_output.hpp"
#include "pmc/core/error.hpp"

namespace pmc::board {
namespace {

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

std::unique_ptr<PacketSink> make_sink(const DeviceRunOptions& o) {
  const int n = int(o.use_pty) + int(!o.tcp.empty()) + int(!o.out.empty());
  if (n != 1) throw bad_input("device: choose exactly one of --pty, --tcp ADDR:PORT, --out FILE");
  if (o.use_pty) return make_pty_sink(o.pty_link);
  if (!o.tcp.empty()) return make_tcp_sink(o.tcp);
  return make_file_sink(o.out);
}

double unix_now_s() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

}  // namespace

phantoms::Trajectory motion_for(const std::string& motion, double duration_s, std::uint64_t seed) {
  if (ends_with(motion, ".csv")) return phantoms::read_motion_csv(motion);
  if (motion == "calibration") return calibration_tumble(duration_s);
  return phantoms::make_scenario(motion, duration_s, unsigned(seed));
}

DeviceRunSummary run_device(const DeviceRunOptions& o, std::ostream& out) {
  if (!(o.scan_tr_ms > 0))
    throw bad_input("--scan-tr-ms: " + std::to_string(o.scan_tr_ms) + " must be > 0");
  if (!(o.pre_roll_s >= 0)) throw bad_input("--pre-roll-s: must be >= 0");
  const bool is_csv = ends_with(o.motion, ".csv");
  double duration_s = o.duration_s;
  phantoms::Trajectory traj = motion_for(o.motion, duration_s > 0 ? duration_s : 30.0, o.seed);
  if (duration_s <= 0)
    duration_s = is_csv && !traj.samples().empty() ? traj.samples().back().t_s : 30.0;
  std::unique_ptr<PacketSource> device;
  if (o.kind.pose_kind()) {
    if (o.packet != PacketFormat::kPose)
      throw bad_input(std::string("--kind ") + tracker_kind_name(o.kind.kind) +
                      " sends pose packets: --packet must be pose");
    if (!o.calibration.empty())
      throw bad_input(std::string("--calibration applies to --kind vectorient, not ") +
                      tracker_kind_name(o.kind.kind));
    device = std::make_unique<PoseTracker>(o.kind.pose_config(o.seed, o.pre_roll_s), traj);
  } else {
    o.kind.check();
    DeviceConfig cfg = DeviceConfig::defaults(o.imperfections, o.seed);
    cfg.packet = o.packet;
    cfg.pre_roll_s = o.pre_roll_s;
    cfg.scan = {o.scan_tr_ms * 1e-3, 0.0, o.scan_s >= 0 ? o.scan_s : duration_s};
    if (!o.calibration.empty()) cfg.calibration = read_calibration(o.calibration);
    const phantoms::ScannerGeometry scanner =
        scanner_for_board(phantoms::ScannerGeometry::defaults(), cfg.board.mech);
    device = std::make_unique<DeviceEmulator>(cfg, traj, scanner);
  }
  PacketSource& dev = *device;
  auto sink = make_sink(o);
  DeviceLog log(o.log);
  const bool paced = o.use_pty || !o.tcp.empty() || o.realtime;
  if (o.use_pty || !o.tcp.empty()) out << sink->describe() << "\n";
  const auto mono0 = std::chrono::steady_clock::now();
  if (paced) out << "epoch_unix_s=" << std::fixed << (unix_now_s() + o.pre_roll_s) << "\n";
  out.flush();
  DeviceRunSummary sum;
  while (dev.next_sample_time_s() < duration_s) {
    const EmittedPacket p = dev.next();
    if (paced) {
      std::this_thread::sleep_until(
          mono0 + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                      std::chrono::duration<double>(p.send_end_time_s + o.pre_roll_s)));
      sink->poll();
    }
    sink->write(p.bytes.data(), p.size);
    log.write(p);
    ++sum.packets;
  }
  if (o.use_pty) std::this_thread::sleep_for(std::chrono::milliseconds(300));  // let readers drain
  sink->finish();
  log.finish();
  sum.dropped = sink->dropped_packets();
  sum.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - mono0).count();
  sum.simulated_s = duration_s + o.pre_roll_s;
  return sum;
}

}  // namespace pmc::board
