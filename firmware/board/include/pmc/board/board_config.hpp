#pragma once
// Sensor physics of the virtual board, every effect switchable, defaults documented in
// docs/board.md (the part or the reasoning behind each number). Host only (Eigen, exceptions).
#include <Eigen/Core>
#include <cstdint>
#include <string>

namespace pmc::board {

// --imperfections: all (default) | calibratable (noise, biases, quantisation, vibration and what
// the calibration run removes; no inter-sensor misalignment, creep, clock error, scanner tilts) |
// none.
enum class Imperfections { kAll, kCalibratable, kNone };
Imperfections parse_imperfections(const std::string& text);  // throws pmc::Error naming the value
std::string to_string(Imperfections imp);

struct AccelPhysics {
  bool noise = true;
  double noise_density_ug_per_sqrt_hz = 400;             // InvenSense MPU-6000 class consumer IMU
  bool quantisation = true;                              // counts at ±kAccelFullScale_g, 16 bit
  bool range = true;                                     // clips at full scale
  bool affine = true;                                    // Eq. 5: T_a and a_0
  Eigen::Vector3d scale_error{0.021, -0.014, 0.009};     // sensitivity tolerance ±3 %
  Eigen::Vector3d cross_axis_sym{0.006, -0.004, 0.005};  // xy, xz, yz (symmetric part)
  Eigen::Vector3d nonsym_rotation_deg{0.25, -0.15,
                                      0.2};        // die-in-package skew: the fit cannot see it
  Eigen::Vector3d offset_mps2{0.45, -0.62, 0.78};  // zero-g offset (±80 mg spec)
  bool kinematic = true;                           // the device is not at the pivot
  bool lpf_delay = true;
  double lpf_delay_ms = 3.0;  // MPU-6000 DLPF_CFG=2 (94 Hz): 3.0 ms
};

struct GyroPhysics {
  bool noise = true;
  double noise_density_dps_per_sqrt_hz = 0.005;  // ARW, MPU-6000 datasheet
  bool quantisation = true;
  bool range = true;
  bool turn_on_bias = true;
  Eigen::Vector3d turn_on_bias_dps{0.9, -1.3, 0.6};  // removed by the start-up average
  bool bias_instability = true;                      // Gauss-Markov in-run drift
  double bias_instability_dps = 0.004;
  double bias_instability_tau_s = 100;
  bool orientation_bias = true;             // depends on the device's attitude to B0
  double orientation_bias_perp_dps = 4.0;   // paper: ±4 dps, mostly ⊥ B0
  double orientation_bias_along_dps = 0.3;  // the small part along B0
  Eigen::Vector3d orientation_bias_axis{0.48, 0.6,
                                        0.64};  // device-frame vector w: b⊥ = 4·(w × b̂0_D)
  bool scale_cross = true;                      // after factory trim
  Eigen::Vector3d scale_error{0.003, -0.002, 0.0025};
  Eigen::Vector3d cross_axis{0.002, -0.0015,
                             0.001};  // xy, xz, yz (also applied transposed-negated)
  bool lpf_delay = true;
  double lpf_delay_ms = 2.8;  // MPU-6000 DLPF_CFG=2 (98 Hz)
};

struct MagPhysics {
  bool noise = true;
  double noise_mT = 0.1;  // 3-axis Hall sensor at ±4 T: 3.3e-5 of 3 T
  bool quantisation = true;
  bool range = true;
  bool affine = true;  // Eq. 6: T_m and m_0 (Hall plate gains, planar Hall)
  Eigen::Vector3d scale_error{-0.018, 0.012, 0.024};
  Eigen::Vector3d cross_axis_sym{0.008, 0.005, -0.006};
  Eigen::Vector3d nonsym_rotation_deg{-0.3, 0.2, 0.35};
  Eigen::Vector3d offset_mT{4.0, -6.0, 3.0};  // Hall offsets + hard-iron of nearby parts
  bool gradient_field = true;                 // |B| changes from gradient activity during the scan
  double gradient_field_mT = 1.0;             // ~10 mT/m readout at ~0.1 m from isocentre
};

struct Mechanics {
  Eigen::Vector3d device_position_object_mm{0, 70, 40};  // on the pineapple's top, off the pivot
  bool misalignment = true;  // between the sensors (a fit cannot see it)
  Eigen::Vector3d mag_misalignment_deg{0.9, -0.6, 1.2};     // separate Hall chip on the PCB
  Eigen::Vector3d gyro_misalignment_deg{0.1, 0.05, -0.08};  // within the IMU package
  bool clock_error = true;
  double clock_error_ppm = -2000;  // internal RC oscillator, ±1 % class: runs 0.2 % slow
  bool creep = true;               // the cable's load slowly rotates the mount
  Eigen::Vector3d creep_axis{1, 0.3, 0};
  double creep_deg = 0.3;
  double creep_tau_s = 120;
  bool compliance = true;              // the cable holds the device back as the object turns:
  double compliance_fraction = 0.015;  // it turns 1.5 % less than the object (Table I: sensor
                                       // angles 1–3 % smaller than registration)
  bool vibration = true;               // gradient-driven bed/board vibration (Fig. 7)
  Eigen::Vector3d vibration_mps2{0.05, 0.10, 0.40};  // scanner axes; bore axis dominates
  double vibration_angle_deg = 0.003;
  bool scanner_tilts = true;
  double b0_tilt_deg = 0.1;  // B0 vs gradient Z
  double b0_tilt_azimuth_deg = 30;
  double gravity_tilt_deg = 0.1;  // gravity out of the YZ plane
};

struct BoardConfig {
  AccelPhysics accel;
  GyroPhysics gyro;
  MagPhysics mag;
  Mechanics mech;
  double sample_rate_hz = 300;
  std::uint64_t seed = 1;
};

// The default board with one profile applied.
BoardConfig make_board_config(Imperfections imp, std::uint64_t seed = 1);

}  // namespace pmc::board
