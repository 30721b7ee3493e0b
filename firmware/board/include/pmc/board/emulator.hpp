#pragma once
// The device emulator: the firmware running on the virtual board along a motion, emitting one
// packet per sensor sample. Steppable and deterministic for a seed, so the virtual-clock scan loop
// can drive it in-process; `pmcsim device` paces the same packets onto a pty, TCP or a file.
// Time: scan time (s); 0 is the end of the pre-roll, power-up is at −pre_roll_s.
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <memory>
#include <optional>

#include "pmc/board/board_config.hpp"
#include "pmc/board/calibration_run.hpp"
#include "pmc/board/virtual_board.hpp"
#include "pmc/board/world.hpp"
#include "pmc/firmware/filter.hpp"
#include "pmc/firmware/packet.hpp"
#include "pmc/phantoms/motion.hpp"
#include "pmc/phantoms/scanner.hpp"

namespace pmc::board {

// kPose: pose packets (rotation-only: translation 0, its flag clear) and a clock packet at 1 Hz.
enum class PacketFormat { kPaper, kExtended, kPose };
PacketFormat parse_packet_format(const std::string& text);  // "paper" | "extended" | "pose"
std::size_t packet_bytes(PacketFormat f);  // one estimate packet (clock packets not included)

struct DeviceConfig {
  BoardConfig board = make_board_config(Imperfections::kAll);
  firmware::FilterSettings filter = firmware::kDefaultFilterSettings;  // b0/g set from the scanner
  PacketFormat packet = PacketFormat::kPaper;
  double pre_roll_s = 5.0;              // held still from power-up to scan time 0
  double baud = 460800;                 // 8N1: 10 bits a byte
  double filter_time_s = 0.9e-3;        // sample ready -> first byte out (the paper's ~900 µs)
  ScanActivity scan{0.0075, 0.0, 0.0};  // vibration and gradient fields only inside [start, end)
  Eigen::Quaterniond q_object_from_device{
      Eigen::AngleAxisd(0.35, Eigen::Vector3d(0.2, 1.0, 0.4).normalized())};
  std::optional<DeviceCalibration> calibration;  // empty: run the calibration in-process

  static DeviceConfig defaults(Imperfections imp, std::uint64_t seed = 1);
};

struct EmittedPacket {
  std::uint64_t index = 0;      // sample number since power-up
  double sample_time_s = 0;     // scan time the sensors sampled (true clock)
  double send_end_time_s = 0;   // scan time the last byte of `bytes` leaves the UART
  firmware::PacketData data{};  // what was encoded (est q, raw counts or pose, seq, device time)
  // The estimate packet, then (pose format, once per second of samples) the clock packet.
  std::array<std::uint8_t, firmware::kMaxPacketBytes + firmware::kClockPacketBytes> bytes{};
  std::size_t size = 0;
  bool has_clock = false;
  firmware::ClockData clock{};                                                     // with has_clock
  Eigen::Quaterniond true_q_scanner_from_device = Eigen::Quaterniond::Identity();  // A(t)·B
  Eigen::Vector3d gyro_bias_true_rad_s = Eigen::Vector3d::Zero();  // in the gyro frame
  Eigen::Vector3d gyro_bias_est_rad_s = Eigen::Vector3d::Zero();
};

// What `pmcsim device` and the virtual loop read packets from: a device of one tracker kind
// (DeviceEmulator: the VectOrient firmware; PoseTracker: an optical or navigator tracker).
class PacketSource {
 public:
  virtual ~PacketSource() = default;
  virtual EmittedPacket next() = 0;
  virtual double next_sample_time_s() const = 0;
};

class DeviceEmulator final : public PacketSource {
 public:
  // Keeps references to neither argument beyond copies: safe with temporaries.
  DeviceEmulator(const DeviceConfig& config, const phantoms::Trajectory& motion,
                 const phantoms::ScannerGeometry& scanner);
  EmittedPacket next() override;
  double next_sample_time_s() const override;
  // The device clock (µs since power-up, wrapping at 2³²) at a scan time on the true clock. It runs
  // at the board's clock error like the sample clock: device time of sample k = k·1e6/f_nominal.
  std::uint32_t device_time_us_at(double scan_time_s) const;
  // The device time of scan time 0 (the end of the pre-roll), as the clock packet sends it.
  std::uint32_t scan0_device_time_us() const { return device_time_us_at(0.0); }
  const DeviceConfig& config() const { return config_; }
  const DeviceCalibration& calibration() const { return calibration_; }
  const firmware::FilterState& filter_state() const { return state_; }
  const VirtualBoard& board() const { return board_; }
  const World& world() const { return *world_; }

 private:
  double sample_time(std::uint64_t k) const;
  double clock_factor() const;  // device clock rate / true rate (1 + clock error)
  firmware::SensorVectors vectors(const BoardSample& s) const;

  DeviceConfig config_;
  phantoms::Trajectory motion_;
  phantoms::ScannerGeometry scanner_;
  DeviceCalibration calibration_;
  std::unique_ptr<World> world_;
  VirtualBoard board_;
  firmware::FilterState state_{};
  std::uint64_t k_ = 0;
  std::uint16_t seq_ = 0;  // one counter for every sequenced packet (estimates and clock)
  double uart_free_s_ = -1e300;
};

// Relative-rotation errors as correction uses them (rad): angle of the error between the
// estimated R̂(t)·R̂(t₀)ᵀ and the true A(t)·A(t₀)ᵀ, and its full geodesic size.
double relative_angle_error_rad(const Eigen::Quaterniond& est_t, const Eigen::Quaterniond& est_t0,
                                const Eigen::Quaterniond& true_t,
                                const Eigen::Quaterniond& true_t0);
double relative_geodesic_error_rad(const Eigen::Quaterniond& est_t,
                                   const Eigen::Quaterniond& est_t0,
                                   const Eigen::Quaterniond& true_t,
                                   const Eigen::Quaterniond& true_t0);
Eigen::Quaterniond to_eigen_wxyz(const float q_wxyz[4]);

}  // namespace pmc::board
