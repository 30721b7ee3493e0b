#pragma once
// Vector, matrix and quaternion math for the firmware (float, header-only, no heap).
// Quaternions are Hamilton, stored w-first. R(q)·v = q ⊗ (0, v) ⊗ q*. The filter's q is
// q_scanner_from_device: v_S = R(q)·v_D.
#include <math.h>

namespace pmc::firmware {

struct Vec3 {
  float x, y, z;
};

struct Quat {
  float w, x, y, z;
};

// Row-major 3x3; rows are what Eq. 1 builds (m1, m2, m3 and h1, h2, h3).
struct Mat3 {
  Vec3 row[3];
};

inline constexpr Quat kQuatIdentity{1.0f, 0.0f, 0.0f, 0.0f};

inline Vec3 add(Vec3 a, Vec3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline Vec3 sub(Vec3 a, Vec3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
inline Vec3 scale(Vec3 a, float s) { return {a.x * s, a.y * s, a.z * s}; }
inline float dot(Vec3 a, Vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline Vec3 cross(Vec3 a, Vec3 b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
inline float norm(Vec3 a) { return sqrtf(dot(a, a)); }

// Returns false (and leaves *out untouched) for a vector too short to have a direction or NaN.
inline bool normalize(Vec3 a, Vec3* out) {
  const float n2 = dot(a, a);
  if (!(n2 > 1e-30f) || !(n2 < 1e30f)) return false;
  *out = scale(a, 1.0f / sqrtf(n2));
  return true;
}

inline Vec3 mul(const Mat3& m, Vec3 v) {
  return {dot(m.row[0], v), dot(m.row[1], v), dot(m.row[2], v)};
}
// mᵀ·v: the rows weighted by v.
inline Vec3 mul_transpose(const Mat3& m, Vec3 v) {
  return add(add(scale(m.row[0], v.x), scale(m.row[1], v.y)), scale(m.row[2], v.z));
}
inline Mat3 transpose(const Mat3& m) {
  return {{{m.row[0].x, m.row[1].x, m.row[2].x},
           {m.row[0].y, m.row[1].y, m.row[2].y},
           {m.row[0].z, m.row[1].z, m.row[2].z}}};
}
inline Mat3 mul(const Mat3& a, const Mat3& b) {
  const Mat3 bt = transpose(b);
  Mat3 r{};
  for (int i = 0; i < 3; ++i) r.row[i] = mul(bt, a.row[i]);
  return r;
}

inline Quat q_mul(Quat a, Quat b) {
  return {
      a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z, a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
      a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x, a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w};
}
inline Quat q_conj(Quat q) { return {q.w, -q.x, -q.y, -q.z}; }
inline float q_norm(Quat q) { return sqrtf(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z); }
inline Quat q_normalized(Quat q) {
  const float s = 1.0f / q_norm(q);
  return {q.w * s, q.x * s, q.y * s, q.z * s};
}

// R(q)·v via v + w·t + u×t with t = 2u×v: no matrix needed.
inline Vec3 rotate(Quat q, Vec3 v) {
  const Vec3 u{q.x, q.y, q.z};
  const Vec3 t = scale(cross(u, v), 2.0f);
  return add(add(v, scale(t, q.w)), cross(u, t));
}
// R(q)ᵀ·v = R(q*)·v.
inline Vec3 rotate_inverse(Quat q, Vec3 v) { return rotate(q_conj(q), v); }

Mat3 matrix_from_quat(Quat q);
// Shepperd's method; m must be a proper rotation. Returns w >= 0.
Quat quat_from_matrix(const Mat3& m);
// Rotation vector (axis·angle, rad) of q, angle in [0, pi].
Vec3 rotation_vector(Quat q);

}  // namespace pmc::firmware
