// pmcsim device: the firmware on the virtual board, streaming packets (pmc::board::run_device).
#include <iostream>

#include "command.hpp"
#include "pmc/board/device_run.hpp"
#include "pmc/core/error.hpp"
#include "pmc/recon/frame_calibration.hpp"
#include "tracker_kind_args.hpp"

namespace {

constexpr const char* kUsage =
    "usage: pmcsim device [--motion NAME|FILE.csv] [--duration-s T] [--pty [--pty-link PATH] | "
    "--tcp ADDR:PORT\n"
    "                     | --out FILE] [--realtime] [--packet paper|extended|pose] "
    "[--imperfections "
    "all|calibratable|none]\n"
    "                     [--scan-tr-ms TR --scan-s S] [--seed N] [--log FILE.csv] [--pre-roll-s "
    "5]\n"
    "                     [--calibration FILE] [--kind vectorient|optical|navigator [--rate-hz X\n"
    "                     | --interval-s S] [--latency-ms X] [--noise-mm X] [--noise-deg X]]\n"
    "Runs the device firmware on the virtual board along a motion (a scenario name, 'calibration' "
    "for a\n"
    "tumble, or a motion CSV) after a pre-roll held still, one packet per 300 Hz sample. pty and "
    "TCP output\n"
    "are paced as a 460800-baud UART; file output runs as fast as possible unless --realtime.\n"
    "stdout: pty=PATH (or tcp=ADDR:PORT), then epoch_unix_s=T (wall clock of scan time 0) when "
    "paced,\n"
    "then packets=N dropped=D. Log columns: t_s,true_qw..qz,est_qw..qz (scan time, "
    "scanner_from_device),\n"
    "seq, device time, send time, raw counts, true and estimated gyro bias.\n"
    "--packet pose: pose packets (rotation only) and a clock packet (device time of scan time 0) "
    "at 1 Hz\n"
    "(docs/packets.md).\n"
    "--frame FRAME.txt: the sensor-to-scanner frame X from `pmcsim calibrate-frame`: the packets\n"
    "carry X*q (a pose kind's translation and rate X*t, X*w), so relative rotations are X*B*X^T\n"
    "(docs/frame-calibration.md); the log's est columns are what the packets carry.\n"
    "Default: --motion stationary --duration-s 30 --packet paper --imperfections all (needs one "
    "output).\n";

int run_device_cmd(pmc::cli::Args& a) {
  pmc::board::DeviceRunOptions o;
  o.motion = a.get_or("--motion", o.motion);
  o.duration_s = a.get_double("--duration-s", -1);
  o.use_pty = a.flag("--pty");
  o.pty_link = a.get_or("--pty-link", "");
  o.tcp = a.get_or("--tcp", "");
  o.out = a.get_or("--out", "");
  o.realtime = a.flag("--realtime");
  o.packet = pmc::board::parse_packet_format(a.get_or("--packet", "paper"));
  o.imperfections = pmc::board::parse_imperfections(a.get_or("--imperfections", "all"));
  o.scan_tr_ms = a.get_double("--scan-tr-ms", o.scan_tr_ms);
  o.scan_s = a.get_double("--scan-s", -1);
  o.pre_roll_s = a.get_double("--pre-roll-s", o.pre_roll_s);
  const long seed = a.get_int("--seed", 1);
  if (seed < 0) throw pmc::bad_input("--seed: " + std::to_string(seed) + " must be >= 0");
  o.seed = std::uint64_t(seed);
  o.log = a.get_or("--log", "");
  o.calibration = a.get_or("--calibration", "");
  o.kind = pmc::cli::read_tracker_kind(a);
  const std::string frame = a.get_or("--frame", "");
  // A pose kind sends pose packets: that is its default format.
  if (o.kind.pose_kind() && !a.get("--packet")) o.packet = pmc::board::PacketFormat::kPose;
  a.finish();
  if (!frame.empty()) o.frame = pmc::recon::read_frame(frame);
  if (!o.pty_link.empty() && !o.use_pty) throw pmc::bad_input("--pty-link needs --pty");
  const auto s = pmc::board::run_device(o, std::cout);
  std::cout << "packets=" << s.packets << " dropped=" << s.dropped << " wall_s=" << s.wall_s
            << " simulated_s=" << s.simulated_s << std::endl;
  return 0;
}

}  // namespace

PMC_REGISTER_COMMAND("device", "emulate the orientation device (firmware on the virtual board)",
                     std::string(kUsage) + pmc::cli::tracker_kind_usage() +
                         "          A pose kind sends --packet pose (its default).",
                     {"--pty", "--realtime"}, run_device_cmd);
