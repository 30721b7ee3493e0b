#pragma once
// Mahony explicit complementary filter (Fig. 2) with gyro-bias integral feedback, a B0 term (k1)
// and a gravity term (k2, k1 ≫ k2) constrained to act only about B0 (Eq. 3), and the start-up
// estimate (gyro bias by running average and Eq. 1 initial orientation while held still).
// x-io Fusion shape: copy kDefaultFilterSettings, change fields, filter_init, then one
// filter_update per sensor sample. The caller owns FilterState; nothing allocates.
#include <stdint.h>

#include "pmc/firmware/calibration.hpp"
#include "pmc/firmware/packet.hpp"
#include "pmc/firmware/vector_math.hpp"

namespace pmc::firmware {

enum class GravityMode : uint8_t {
  kCompensated,  // the paper: reference a_r shares the measured z (Eq. 3), so a_r ⊥-part fixed
  kExactProjection,  // the compensated error projected exactly onto the measured B0 direction
  kPlainMahony,      // no compensation: gravity reference fixed at the nominal up direction
};

struct FilterSettings {
  float sample_rate_hz;     // the sensors' output rate = the packet rate
  float k_b0_per_s;         // k1: magnetometer (B0) loop gain
  float k_gravity_per_s;    // k2: gravity loop gain (time constant 1/k2 = 10 s)
  float ki_b0_per_s2;       // integral (bias) gain of the B0 loop
  float ki_gravity_per_s2;  // integral (bias) gain of the gravity loop
  GravityMode gravity_mode;
  bool startup_enabled;   // false: start from identity with zero bias and converge
  float startup_begin_s;  // device held still in [begin, end) after power-up
  float startup_end_s;
  Vec3 b0_scanner;       // nominal B0 direction in S (configuration, not a literal)
  Vec3 gravity_scanner;  // nominal gravity direction in S (points down)
  SensorScales scales;
  SensorCalibration accel_calibration;
  SensorCalibration mag_calibration;
  // Gyro bias that depends on the device's attitude to B0 (the paper's ±4 dps), from the
  // calibration run: bias = b + K·b̂0_D with b̂0_D the estimated B0 direction in D. Zero: not
  // modelled.
  Mat3 gyro_b0_bias_rad_s;
};

// Default gains: k1 = 2 s⁻¹ sits under the Eq. 4 bound of the default board's magnetometer
// (docs/firmware.md); k2 = 0.1 s⁻¹ gives the paper's 10 s gravity time constant; the integral gains
// make the B0 loop critically damped and the gravity loop ζ = 0.5 (faster bias settling).
inline constexpr FilterSettings kDefaultFilterSettings{
    300.0f,
    2.0f,
    0.1f,
    1.0f,
    0.01f,
    GravityMode::kCompensated,
    true,
    2.0f,
    4.0f,
    {0.0f, 0.0f, 1.0f},
    {0.0f, -1.0f, 0.0f},
    {kAccelFullScale_g * 9.80665f / 32768.0f, kGyroFullScale_dps * 0.017453292f / 32768.0f,
     kMagFullScale_T / 32768.0f},
    kCalibrationIdentity,
    kCalibrationIdentity,
    {{{0.0f, 0.0f, 0.0f}, {0.0f, 0.0f, 0.0f}, {0.0f, 0.0f, 0.0f}}},
};

enum class FilterPhase : uint8_t {
  kWaiting,    // before the start-up window: per-sample Eq. 1, no gyro
  kAveraging,  // inside the window: accumulating
  kRunning,    // the complementary filter
  kBadConfig,  // B0 ∥ gravity in the settings: output stays identity
};

struct StartupAccumulator {
  Vec3 gyro_sum;
  Vec3 accel_sum;
  Vec3 mag_sum;
  uint32_t count;
};

struct FilterState {
  Quat q_scanner_from_device;
  Vec3 gyro_bias_rad_s;  // integral feedback's bias (device frame), without the K·b̂0_D part
  Mat3 h;                // Eq. 1 reference frame from the settings
  uint32_t sample_count;
  FilterPhase phase;
  StartupAccumulator startup;
  Vec3 last_error;  // k1·e_B0 + k2·e_g of the last update, rad/s (diagnostic)
};

// Calibrated sensor vectors of one sample (what the filter core consumes).
struct SensorVectors {
  Vec3 gyro_rad_s;
  Vec3 accel;  // unit-sphere units (≈ −g direction at rest)
  Vec3 mag;    // unit-sphere units (B0 direction)
};

void filter_init(FilterState* state, const FilterSettings& settings);
SensorVectors sensor_vectors(const FilterSettings& cfg, const RawSample& sample);
// One update at the sensor rate: start-up bookkeeping, then the complementary filter.
void filter_update(FilterState* state, const FilterSettings& cfg, const RawSample& sample);
// The same on already converted, calibrated vectors (a host running unquantised sensors).
void filter_update_vectors(FilterState* state, const FilterSettings& cfg, const SensorVectors& v);
// The filter core alone, on calibrated vectors (used by start-up-free tests and the bench).
void filter_step(FilterState* state, const FilterSettings& cfg, const SensorVectors& v);
// The whole bias estimate the filter subtracts: integral part + K·b̂0_D.
Vec3 total_bias(const FilterState& state, const FilterSettings& cfg);

}  // namespace pmc::firmware
