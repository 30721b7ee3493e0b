#pragma once
// Eq. 1 of the paper: orientation from one accelerometer and one magnetometer reading, B0 primary.
//   H (rows h1, h2, h3) from the scanner-frame B0 and gravity directions;
//   M (rows m1, m2, m3) from the same vectors observed in the device frame.
// Since M = H·R(q̂) for v_S = R(q̂)·v_D, R(q̂) = Hᵀ·M (= M for the paper's H = I).
#include "pmc/firmware/vector_math.hpp"

namespace pmc::firmware {

// h1 = B0×g/|..|, h2 = B0×h1/|..|, h3 = B0/|B0|. With B0 = +Z and g = −Y, H = I.
// Returns false when the two directions are (anti)parallel or zero.
bool make_reference_frame(Vec3 b0_scanner, Vec3 gravity_scanner, Mat3* h);

// accel_device is what the accelerometer reads (−g at rest), mag_device the B0 reading, any length.
// m1 = m×(−a), m2 = m×m1, m3 = m. Returns false for degenerate inputs.
bool orientation_from_vectors(const Mat3& h, Vec3 accel_device, Vec3 mag_device,
                              Quat* q_scanner_from_device);

}  // namespace pmc::firmware
