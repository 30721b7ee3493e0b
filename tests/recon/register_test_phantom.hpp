#pragma once
// The registration tests' phantom: a pineapple-like ellipsoid set rasterised analytically at a
// known pose (each voxel's sub-samples mapped through the inverse pose — no image resampling).
#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <thread>
#include <vector>

#include <Eigen/Geometry>

#include "pmc/recon/register.hpp"

namespace pmc_register_test {

using pmc::recon::Image3;
using pmc::recon::RigidPose;

struct Blob {
  Eigen::Vector3d centre_mm, semi_mm;
  float value;
};

// Painter's order, object frame, long axis along X: body, core, crown, and asymmetric "eyes" so
// that a roll about X is observable.
inline std::vector<Blob> pineapple_like(double scale) {
  std::vector<Blob> b = {{{0, 0, 0}, {75, 50, 50}, 1.0f},      {{0, 3, -2}, {60, 10, 10}, 1.6f},
                         {{88, 0, 0}, {22, 16, 16}, 0.6f},     {{30, 25, 20}, {8, 8, 8}, 0.4f},
                         {{-40, -20, 25}, {10, 10, 10}, 1.3f}, {{10, 30, -30}, {7, 7, 7}, 0.2f},
                         {{-20, 0, -35}, {12, 6, 6}, 1.8f},    {{45, -30, -10}, {6, 9, 6}, 0.5f}};
  for (auto& x : b) {
    x.centre_mm *= scale;
    x.semi_mm *= scale;
  }
  return b;
}

inline float value_at(const std::vector<Blob>& blobs, const Eigen::Vector3d& x) {
  float v = 0;
  for (const auto& b : blobs)
    if (((x - b.centre_mm).array() / b.semi_mm.array()).matrix().squaredNorm() <= 1.0) v = b.value;
  return v;
}

inline Image3 centred_grid(std::array<int, 3> n, Eigen::Vector3d spacing_mm) {
  Image3 img;
  img.n = n;
  img.spacing_mm = spacing_mm;
  for (int d = 0; d < 3; ++d) img.origin_mm[d] = -(n[d] / 2) * spacing_mm[d];
  img.data.assign(img.size(), 0.0f);
  return img;
}

// Image of the object moved by pose (x_moved = R·x + t): value(y) = f(Rᵀ(y − t)), partial volume
// by sub-samples of at most 0.5 mm per axis.
inline Image3 rasterise(const std::vector<Blob>& blobs, Image3 img, const RigidPose& pose) {
  int ss[3];
  for (int d = 0; d < 3; ++d)
    ss[d] = std::max(1, static_cast<int>(std::ceil(img.spacing_mm[d] / 0.5)));
  const Eigen::Matrix3d Rt = pose.R_scanner.transpose();
  auto slab = [&](int k_begin, int k_step) {
    for (int k = k_begin; k < img.n[2]; k += k_step)
      for (int j = 0; j < img.n[1]; ++j)
        for (int i = 0; i < img.n[0]; ++i) {
          double acc = 0;
          for (int c = 0; c < ss[2]; ++c)
            for (int b = 0; b < ss[1]; ++b)
              for (int a = 0; a < ss[0]; ++a) {
                const Eigen::Vector3d y =
                    img.position_mm(i + (a + 0.5) / ss[0] - 0.5, j + (b + 0.5) / ss[1] - 0.5,
                                    k + (c + 0.5) / ss[2] - 0.5);
                acc += static_cast<double>(value_at(blobs, Rt * (y - pose.t_scanner_mm)));
              }
          img.at(i, j, k) = static_cast<float>(acc / (ss[0] * ss[1] * ss[2]));
        }
  };
  std::thread other(slab, 1, 2);
  slab(0, 2);
  other.join();
  return img;
}

inline RigidPose make_pose(double angle_deg, Eigen::Vector3d axis, Eigen::Vector3d t_mm) {
  return {
      Eigen::AngleAxisd(angle_deg * std::numbers::pi / 180, axis.normalized()).toRotationMatrix(),
      t_mm};
}

inline double angle_between_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b)) * 180 / std::numbers::pi;
}

// Smallest centred grid holding the object at both poses with a 5 mm margin: nothing is cut off.
inline std::array<int, 3> fov_voxels(const std::vector<Blob>& blobs, const RigidPose& pose,
                                     const Eigen::Vector3d& spacing_mm) {
  Eigen::Vector3d half = Eigen::Vector3d::Zero();
  for (const auto& b : blobs)
    for (const Eigen::Matrix3d& R :
         {Eigen::Matrix3d(Eigen::Matrix3d::Identity()), pose.R_scanner}) {
      const Eigen::Vector3d c =
          R * b.centre_mm + (R == pose.R_scanner ? pose.t_scanner_mm : Eigen::Vector3d::Zero());
      const Eigen::Vector3d extent = (R * b.semi_mm.asDiagonal()).rowwise().norm();
      half = half.cwiseMax((c.cwiseAbs() + extent));
    }
  std::array<int, 3> n{};
  for (int d = 0; d < 3; ++d)
    n[d] = 2 * static_cast<int>(std::ceil((half[d] + 5.0) / spacing_mm[d]));
  return n;
}

inline const Eigen::Vector3d kCoarse{2.0, 2.0, 4.0};

struct Pair {
  Image3 fixed, moving;
};

inline Pair make_pair(const RigidPose& truth, const Eigen::Vector3d& spacing_mm) {
  const auto blobs = pineapple_like(1.0);
  const Image3 grid = centred_grid(fov_voxels(blobs, truth, spacing_mm), spacing_mm);
  return {rasterise(blobs, grid, RigidPose{}), rasterise(blobs, grid, truth)};
}

inline double rotation_error_deg(const RigidPose& reg, const RigidPose& truth) {
  return pmc::recon::axis_angle_of(reg.R_scanner.transpose() * truth.R_scanner).angle_deg;
}

}  // namespace pmc_register_test
