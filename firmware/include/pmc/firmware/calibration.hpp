#pragma once
// Calibration *application* (Eqs. 5–6). The sensor models are
//   accel: a_raw = T_a·(â·|g + a(t)| + μ_a) + a_0,   mag: m_raw = T_m·m̂(B_s) + μ_m + m_0,
// so the firmware inverts them: x_cal = C·(x_raw − offset) with C = T⁻¹ (scaled so that the
// fitted ellipsoid maps onto the unit sphere). The fit itself is host code (pmc::board).
#include <stdint.h>

#include "pmc/firmware/vector_math.hpp"

namespace pmc::firmware {

struct SensorCalibration {
  Mat3 transform;  // C: raw physical units -> unit sphere
  Vec3 offset;     // in raw physical units (m/s² or T)
};

inline constexpr SensorCalibration kCalibrationIdentity{
    {{{1.0f, 0.0f, 0.0f}, {0.0f, 1.0f, 0.0f}, {0.0f, 0.0f, 1.0f}}}, {0.0f, 0.0f, 0.0f}};

inline Vec3 apply_calibration(const SensorCalibration& c, Vec3 raw) {
  return mul(c.transform, sub(raw, c.offset));
}

// Count scales of the board's sensors (full scale / 32768), the settings a device is built with.
struct SensorScales {
  float accel_mps2_per_count;
  float gyro_rad_s_per_count;
  float mag_tesla_per_count;
};

// One sample as the sensors deliver it: accelerometer xyz, gyro xyz, magnetometer xyz counts
// (the order of the packets' raw field).
struct RawSample {
  int16_t raw[9];
};

}  // namespace pmc::firmware
