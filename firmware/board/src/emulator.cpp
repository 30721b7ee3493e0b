#include "pmc/board/emulator.hpp"

#include <cmath>

#include "pmc/core/error.hpp"

namespace pmc::board {
namespace {

firmware::Vec3 fv(const Eigen::Vector3d& v) { return {float(v(0)), float(v(1)), float(v(2))}; }

}  // namespace

PacketFormat parse_packet_format(const std::string& text) {
  if (text == "paper") return PacketFormat::kPaper;
  if (text == "extended") return PacketFormat::kExtended;
  if (text == "pose") return PacketFormat::kPose;
  throw bad_input("--packet: '" + text +
                  "' is not a packet format (expected paper, extended or pose)");
}

std::size_t packet_bytes(PacketFormat f) {
  switch (f) {
    case PacketFormat::kPaper:
      return firmware::kPaperPacketBytes;
    case PacketFormat::kExtended:
      return firmware::kExtendedPacketBytes;
    case PacketFormat::kPose:
      break;
  }
  return firmware::kPosePacketBytes;
}

DeviceConfig DeviceConfig::defaults(Imperfections imp, std::uint64_t seed) {
  DeviceConfig c;
  c.board = make_board_config(imp, seed);
  return c;
}

DeviceEmulator::DeviceEmulator(const DeviceConfig& config, const phantoms::Trajectory& motion,
                               const phantoms::ScannerGeometry& scanner)
    : config_(config), motion_(motion), scanner_(scanner), board_(config.board) {
  if (!(config_.board.sample_rate_hz > 0) || !(config_.baud > 0) || !(config_.pre_roll_s >= 0))
    throw bad_input("device: sample_rate_hz, baud must be > 0 and pre_roll_s >= 0");
  calibration_ =
      config_.calibration ? *config_.calibration : run_calibration(config_.board, scanner_);
  config_.filter.sample_rate_hz = float(config_.board.sample_rate_hz);
  config_.filter.b0_scanner = fv(scanner_.b0_nominal);
  config_.filter.gravity_scanner = fv(scanner_.gravity_nominal);
  config_.filter.accel_calibration = to_firmware(calibration_.accel);
  config_.filter.mag_calibration = to_firmware(calibration_.mag);
  if (calibration_.gyro.fitted)
    config_.filter.gyro_b0_bias_rad_s = to_firmware(calibration_.gyro.k_rad_s);
  world_ = std::make_unique<World>(motion_, scanner_, config_.board, config_.q_object_from_device,
                                   config_.scan, -config_.pre_roll_s);
  firmware::filter_init(&state_, config_.filter);
}

double DeviceEmulator::clock_factor() const {
  const Mechanics& m = config_.board.mech;
  return 1.0 + (m.clock_error ? m.clock_error_ppm * 1e-6 : 0.0);
}

double DeviceEmulator::sample_time(std::uint64_t k) const {
  const double rate_hz = config_.board.sample_rate_hz * clock_factor();
  return double(k) / rate_hz - config_.pre_roll_s;
}

std::uint32_t DeviceEmulator::device_time_us_at(double scan_time_s) const {
  const double us = (scan_time_s + config_.pre_roll_s) * clock_factor() * 1e6;
  return std::uint32_t(std::uint64_t(std::llround(std::max(0.0, us))) & 0xFFFFFFFFu);
}

double DeviceEmulator::next_sample_time_s() const { return sample_time(k_); }

firmware::SensorVectors DeviceEmulator::vectors(const BoardSample& s) const {
  // Quantised sensors go through the firmware's own count conversion; unquantised ones are fed
  // as floats (the only way to switch quantisation off with a counts interface).
  firmware::SensorVectors v = firmware::sensor_vectors(config_.filter, s.counts);
  const BoardConfig& b = config_.board;
  if (!b.gyro.quantisation) v.gyro_rad_s = fv(s.gyro_rad_s);
  if (!b.accel.quantisation)
    v.accel = firmware::apply_calibration(config_.filter.accel_calibration, fv(s.accel_mps2));
  if (!b.mag.quantisation)
    v.mag = firmware::apply_calibration(config_.filter.mag_calibration, fv(s.mag_T));
  return v;
}

EmittedPacket DeviceEmulator::next() {
  EmittedPacket p;
  p.index = k_;
  p.sample_time_s = sample_time(k_);
  const double dt_s = sample_time(k_ + 1) - p.sample_time_s;
  const World& w = *world_;
  const BoardSample s = board_.sample([&w](double t) { return w.at(t); }, p.sample_time_s, dt_s);
  const firmware::SensorVectors v = vectors(s);
  firmware::filter_update_vectors(&state_, config_.filter, v);
  const firmware::Quat q = state_.q_scanner_from_device;
  p.data = {
      {q.w, q.x, q.y, q.z},
      {},
      seq_,
      std::uint32_t(std::uint64_t(std::llround(double(k_) * 1e6 / config_.board.sample_rate_hz)) &
                    0xFFFFFFFFu)};
  ++seq_;
  for (int i = 0; i < 9; ++i) p.data.raw[i] = s.counts.raw[i];
  switch (config_.packet) {
    case PacketFormat::kPaper:
      p.size = firmware::encode_paper(p.data, p.bytes.data());
      break;
    case PacketFormat::kExtended:
      p.size = firmware::encode_extended(p.data, p.bytes.data());
      break;
    case PacketFormat::kPose: {
      // Rotation-only: no translation (flag clear); the rate is the bias-corrected gyro, rotated
      // into the scanner frame by the new estimate.
      const firmware::Vec3 rate = firmware::rotate(
          q, firmware::sub(v.gyro_rad_s, firmware::total_bias(state_, config_.filter)));
      p.data.rate_rad_s[0] = rate.x;
      p.data.rate_rad_s[1] = rate.y;
      p.data.rate_rad_s[2] = rate.z;
      p.size = firmware::encode_pose(p.data, p.bytes.data());
      break;
    }
  }
  const double baud = config_.baud * clock_factor();
  const double start = std::max(p.sample_time_s + config_.filter_time_s, uart_free_s_);
  uart_free_s_ = start + double(p.size) * 10.0 / baud;
  // Pose mode: a clock packet once per second of samples (from sample 0 on), right behind the
  // estimate; its device time is the moment its own first byte goes out.
  const auto per_second = std::uint64_t(std::llround(config_.board.sample_rate_hz));
  if (config_.packet == PacketFormat::kPose && per_second > 0 && k_ % per_second == 0) {
    p.has_clock = true;
    p.clock.seq = seq_++;
    p.clock.device_time_us = device_time_us_at(uart_free_s_);
    p.clock.scan0_device_time_us = scan0_device_time_us();
    p.clock.flags = firmware::kClockFlagScan0Valid;
    const std::size_t n = firmware::encode_clock(p.clock, p.bytes.data() + p.size);
    p.size += n;
    uart_free_s_ += double(n) * 10.0 / baud;
  }
  p.send_end_time_s = uart_free_s_;
  p.true_q_scanner_from_device = w.true_scanner_from_device(p.sample_time_s);
  p.gyro_bias_true_rad_s = board_.last_gyro_bias_rad_s();
  const firmware::Vec3 b = firmware::total_bias(state_, config_.filter);
  p.gyro_bias_est_rad_s = {b.x, b.y, b.z};
  ++k_;
  return p;
}

Eigen::Quaterniond to_eigen_wxyz(const float q[4]) {
  return Eigen::Quaterniond(double(q[0]), double(q[1]), double(q[2]), double(q[3])).normalized();
}

double relative_geodesic_error_rad(const Eigen::Quaterniond& est_t,
                                   const Eigen::Quaterniond& est_t0,
                                   const Eigen::Quaterniond& true_t,
                                   const Eigen::Quaterniond& true_t0) {
  return (est_t * est_t0.conjugate()).angularDistance(true_t * true_t0.conjugate());
}

double relative_angle_error_rad(const Eigen::Quaterniond& est_t, const Eigen::Quaterniond& est_t0,
                                const Eigen::Quaterniond& true_t,
                                const Eigen::Quaterniond& true_t0) {
  const double a = Eigen::AngleAxisd(est_t * est_t0.conjugate()).angle();
  const double b = Eigen::AngleAxisd(true_t * true_t0.conjugate()).angle();
  auto wrap = [](double x) { return x > M_PI ? 2 * M_PI - x : x; };
  return std::abs(wrap(a) - wrap(b));
}

}  // namespace pmc::board
