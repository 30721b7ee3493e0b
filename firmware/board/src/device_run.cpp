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

// The device's packets with X applied to what they report in the scanner frame: q' = X·q̂ (so
// R̂'(t)·R̂'(t₀)ᵀ = X·R̂(t)·R̂(t₀)ᵀ·Xᵀ), and for pose packets t' = X·t̂ and ω' = X·ω (so the FOV shift
// t̂' − G'·t̂'₀ = X·Δ). The estimate packet is re-encoded in its format; a clock packet behind it is
// unchanged.
class FramedSource final : public PacketSource {
 public:
  FramedSource(std::unique_ptr<PacketSource> inner, const Eigen::Quaterniond& x, PacketFormat f)
      : inner_(std::move(inner)), x_(x.normalized()), format_(f) {}
  EmittedPacket next() override {
    EmittedPacket p = inner_->next();
    const Eigen::Quaterniond q = (x_ * Eigen::Quaterniond(p.data.q_wxyz[0], p.data.q_wxyz[1],
                                                          p.data.q_wxyz[2], p.data.q_wxyz[3]))
                                     .normalized();
    p.data.q_wxyz[0] = float(q.w());
    p.data.q_wxyz[1] = float(q.x());
    p.data.q_wxyz[2] = float(q.y());
    p.data.q_wxyz[3] = float(q.z());
    for (float* v : {p.data.t_mm, p.data.rate_rad_s}) {
      const Eigen::Vector3d r = x_ * Eigen::Vector3d(v[0], v[1], v[2]);
      for (int k = 0; k < 3; ++k) v[k] = float(r[k]);
    }
    std::size_t n = 0;
    if (format_ == PacketFormat::kPaper)
      n = firmware::encode_paper(p.data, p.bytes.data());
    else if (format_ == PacketFormat::kExtended)
      n = firmware::encode_extended(p.data, p.bytes.data());
    else
      n = firmware::encode_pose(p.data, p.bytes.data());
    if (n != packet_bytes(format_)) throw internal_error("device --frame: packet size changed");
    return p;
  }
  double next_sample_time_s() const override { return inner_->next_sample_time_s(); }

 private:
  std::unique_ptr<PacketSource> inner_;
  Eigen::Quaterniond x_;
  PacketFormat format_;
};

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
  if (o.frame) device = std::make_unique<FramedSource>(std::move(device), *o.frame, o.packet);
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
