#include "pmc/firmware/vector_math.hpp"

namespace pmc::firmware {

Mat3 matrix_from_quat(Quat q) {
  const float ww = q.w * q.w, xx = q.x * q.x, yy = q.y * q.y, zz = q.z * q.z;
  const float xy = q.x * q.y, xz = q.x * q.z, yz = q.y * q.z;
  const float wx = q.w * q.x, wy = q.w * q.y, wz = q.w * q.z;
  return {{{ww + xx - yy - zz, 2.0f * (xy - wz), 2.0f * (xz + wy)},
           {2.0f * (xy + wz), ww - xx + yy - zz, 2.0f * (yz - wx)},
           {2.0f * (xz - wy), 2.0f * (yz + wx), ww - xx - yy + zz}}};
}

Quat quat_from_matrix(const Mat3& m) {
  const float m00 = m.row[0].x, m11 = m.row[1].y, m22 = m.row[2].z;
  const float trace = m00 + m11 + m22;
  Quat q{};
  // Pick the largest of w, x, y, z to divide by, so no branch loses precision.
  if (trace > m00 && trace > m11 && trace > m22) {
    const float s = 2.0f * sqrtf(1.0f + trace);
    q = {0.25f * s, (m.row[2].y - m.row[1].z) / s, (m.row[0].z - m.row[2].x) / s,
         (m.row[1].x - m.row[0].y) / s};
  } else if (m00 > m11 && m00 > m22) {
    const float s = 2.0f * sqrtf(1.0f + m00 - m11 - m22);
    q = {(m.row[2].y - m.row[1].z) / s, 0.25f * s, (m.row[0].y + m.row[1].x) / s,
         (m.row[0].z + m.row[2].x) / s};
  } else if (m11 > m22) {
    const float s = 2.0f * sqrtf(1.0f + m11 - m00 - m22);
    q = {(m.row[0].z - m.row[2].x) / s, (m.row[0].y + m.row[1].x) / s, 0.25f * s,
         (m.row[1].z + m.row[2].y) / s};
  } else {
    const float s = 2.0f * sqrtf(1.0f + m22 - m00 - m11);
    q = {(m.row[1].x - m.row[0].y) / s, (m.row[0].z + m.row[2].x) / s,
         (m.row[1].z + m.row[2].y) / s, 0.25f * s};
  }
  if (q.w < 0.0f) q = {-q.w, -q.x, -q.y, -q.z};
  return q_normalized(q);
}

Vec3 rotation_vector(Quat q) {
  if (q.w < 0.0f) q = {-q.w, -q.x, -q.y, -q.z};
  const Vec3 u{q.x, q.y, q.z};
  const float s = norm(u);
  if (s < 1e-12f) return scale(u, 2.0f);
  const float angle = 2.0f * atan2f(s, q.w);
  return scale(u, angle / s);
}

}  // namespace pmc::firmware
