#include "pmc/firmware/triad.hpp"

namespace pmc::firmware {
namespace {

// Rows (v1, v2, v3) of the frame built from a primary direction and a second non-parallel one.
bool frame_rows(Vec3 primary, Vec3 secondary, Mat3* rows) {
  Vec3 r1{}, r2{}, r3{};
  if (!normalize(cross(primary, secondary), &r1)) return false;
  if (!normalize(cross(primary, r1), &r2)) return false;
  if (!normalize(primary, &r3)) return false;
  *rows = {{r1, r2, r3}};
  return true;
}

}  // namespace

bool make_reference_frame(Vec3 b0_scanner, Vec3 gravity_scanner, Mat3* h) {
  return frame_rows(b0_scanner, gravity_scanner, h);
}

bool orientation_from_vectors(const Mat3& h, Vec3 accel_device, Vec3 mag_device,
                              Quat* q_scanner_from_device) {
  Mat3 m{};
  if (!frame_rows(mag_device, scale(accel_device, -1.0f), &m)) return false;
  *q_scanner_from_device = quat_from_matrix(mul(transpose(h), m));
  return true;
}

}  // namespace pmc::firmware
