// register_images(): validation, pose reporting and scanner-frame resampling. The ITK part lives
// in register_itk.cpp.
#include "pmc/recon/register.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <Eigen/Geometry>

#include "pmc/core/error.hpp"
#include "register_internal.hpp"

namespace pmc::recon {
namespace {

void check_image(const Image3& img, const char* which) {
  const std::string name = std::string("register: ") + which;
  if (img.n[0] < 4 || img.n[1] < 4 || img.n[2] < 4)
    throw bad_input(name + " image size " + std::to_string(img.n[0]) + "x" +
                    std::to_string(img.n[1]) + "x" + std::to_string(img.n[2]) +
                    " must be at least 4x4x4");
  if (img.data.size() != img.size())
    throw internal_error(name + " image has " + std::to_string(img.data.size()) +
                         " values, expected " + std::to_string(img.size()));
  if (!(img.spacing_mm.minCoeff() > 0)) throw bad_input(name + " spacing_mm must be > 0");
  const float peak = *std::max_element(img.data.begin(), img.data.end());
  if (!(peak > 0))
    throw bad_input(name + " image has no positive voxel (max " + std::to_string(peak) + ")");
}

void check_settings(const RegistrationSettings& s) {
  if (s.shrink_factors.empty() || s.shrink_factors.size() != s.smoothing_sigmas_voxels.size())
    throw bad_input("register: shrink_factors (" + std::to_string(s.shrink_factors.size()) +
                    ") and smoothing_sigmas_voxels (" +
                    std::to_string(s.smoothing_sigmas_voxels.size()) +
                    ") must be non-empty and of equal length");
  for (int f : s.shrink_factors)
    if (f < 1) throw bad_input("register: shrink factor " + std::to_string(f) + " must be >= 1");
  if (!(s.relaxation > 0 && s.relaxation < 1))
    throw bad_input("register: relaxation=" + std::to_string(s.relaxation) + " must be in (0, 1)");
  const std::size_t levels = s.shrink_factors.size();
  if (s.first_step_mm.size() != levels || s.min_step_mm.size() != levels)
    throw bad_input("register: first_step_mm (" + std::to_string(s.first_step_mm.size()) +
                    ") and min_step_mm (" + std::to_string(s.min_step_mm.size()) +
                    ") need one value per level (" + std::to_string(levels) + ")");
  for (std::size_t l = 0; l < levels; ++l)
    if (!(s.min_step_mm[l] > 0) || !(s.min_step_mm[l] < s.first_step_mm[l]))
      throw bad_input("register: level " + std::to_string(l) +
                      " needs 0 < min_step_mm=" + std::to_string(s.min_step_mm[l]) +
                      " < first_step_mm=" + std::to_string(s.first_step_mm[l]));
  if (s.max_iterations_per_level < 1 || s.threads < 1 || !(s.mask_margin_mm >= 0))
    throw bad_input(
        "register: need max_iterations_per_level >= 1, threads >= 1 and mask_margin_mm >= 0");
  for (int st : s.regular_stride)
    if (st < 1) throw bad_input("register: regular_stride " + std::to_string(st) + " must be >= 1");
  if (!(s.flatten_sigma_voxels > 0) || s.flatten_passes < 1)
    throw bad_input("register: flatten_sigma_voxels=" + std::to_string(s.flatten_sigma_voxels) +
                    " must be > 0 and flatten_passes=" + std::to_string(s.flatten_passes) +
                    " >= 1");
  if (s.robust_passes < 0 || !(s.robust_cutoff > 0) || !(s.robust_floor >= 0))
    throw bad_input(
        "register: robust_passes must be >= 0, robust_cutoff > 0 and robust_floor >= 0");
}

// Trilinear at continuous index ijk; 0 outside [0, n−1] per axis (a rounding hair outside the
// border planes still counts as inside, so a face of the grid is not lost to 1e-12 errors).
float trilinear(const Image3& img, const Eigen::Vector3d& ijk) {
  int i0[3];
  double f[3];
  for (int d = 0; d < 3; ++d) {
    const double x = ijk[d];
    const int n = img.n[d];
    if (x < -1e-6 || x > n - 1 + 1e-6) return 0.0f;
    i0[d] = std::clamp(static_cast<int>(std::floor(x)), 0, std::max(0, n - 2));
    f[d] = n > 1 ? std::clamp(x - i0[d], 0.0, 1.0) : 0.0;
  }
  double acc = 0;
  for (int c = 0; c < 8; ++c) {
    const int b[3] = {c & 1, (c >> 1) & 1, (c >> 2) & 1};
    const double w = (b[0] ? f[0] : 1 - f[0]) * (b[1] ? f[1] : 1 - f[1]) * (b[2] ? f[2] : 1 - f[2]);
    if (w == 0) continue;
    acc += w * static_cast<double>(img.at(i0[0] + b[0], i0[1] + b[1], i0[2] + b[2]));
  }
  return static_cast<float>(acc);
}

}  // namespace

AxisAngle axis_angle_of(const Eigen::Matrix3d& R) {
  Eigen::Quaterniond q(R);  // Eigen stores xyzw; read through w()/x()/y()/z() only
  q.normalize();
  if (q.w() < 0) q.coeffs() *= -1.0;
  AxisAngle out;
  out.quaternion_wxyz = {q.w(), q.x(), q.y(), q.z()};
  const double s = q.vec().norm();
  out.angle_deg = 2.0 * std::atan2(s, q.w()) * 180.0 / std::numbers::pi;
  if (s > 1e-12) out.axis = q.vec() / s;
  return out;
}

Image3 resample_rigid(const Image3& moving, const Image3& grid, const RigidPose& pose) {
  Image3 out = grid;
  out.data.assign(grid.size(), 0.0f);
  const Eigen::Matrix3d to_index = (moving.direction * moving.spacing_mm.asDiagonal()).inverse();
  for (int k = 0; k < grid.n[2]; ++k)
    for (int j = 0; j < grid.n[1]; ++j)
      for (int i = 0; i < grid.n[0]; ++i) {
        const Eigen::Vector3d y = pose.R_scanner * grid.position_mm(i, j, k) + pose.t_scanner_mm;
        out.at(i, j, k) = trilinear(moving, to_index * (y - moving.origin_mm));
      }
  return out;
}

std::vector<unsigned char> inlier_mask(const Image3& fixed, const Image3& warped, double cutoff,
                                       double floor) {
  const float peak = *std::max_element(fixed.data.begin(), fixed.data.end());
  std::vector<float> residuals;
  std::vector<unsigned char> keep(fixed.size(), 1);
  const float object = 0.1f * peak;
  for (std::size_t v = 0; v < fixed.size(); ++v)
    if (fixed.data[v] > object || warped.data[v] > object)
      residuals.push_back(std::abs(fixed.data[v] - warped.data[v]));
  if (residuals.empty()) return keep;
  auto mid = residuals.begin() + static_cast<std::ptrdiff_t>(residuals.size() / 2);
  std::nth_element(residuals.begin(), mid, residuals.end());
  const double sigma = 1.4826 * static_cast<double>(*mid);  // |residuals|: MAD about 0
  const double limit = std::max(cutoff * sigma, floor * static_cast<double>(peak));
  for (std::size_t v = 0; v < fixed.size(); ++v)
    if ((fixed.data[v] > object || warped.data[v] > object) &&
        static_cast<double>(std::abs(fixed.data[v] - warped.data[v])) > limit)
      keep[v] = 0;
  return keep;
}

RegistrationResult register_images(const Image3& fixed, const Image3& moving,
                                   const RegistrationSettings& settings) {
  check_image(fixed, "fixed");
  check_image(moving, "moving");
  check_settings(settings);
  RegistrationResult r;
  if (settings.intensity == RegistrationIntensity::kFlatten) {
    // Both images alike; the moments initialisation then no longer leans to the bright side either.
    const double sigma_mm = settings.flatten_sigma_voxels *
                            std::max(fixed.spacing_mm.maxCoeff(), moving.spacing_mm.maxCoeff());
    const Image3 ff = detail::flatten_intensity(fixed, sigma_mm, settings.flatten_passes);
    const Image3 mf = detail::flatten_intensity(moving, sigma_mm, settings.flatten_passes);
    r = detail::register_itk(ff, mf, settings);
  } else {
    r = detail::register_itk(fixed, moving, settings);
  }
  r.rotation = axis_angle_of(r.pose.R_scanner);
  r.translation_mm = r.pose.t_scanner_mm;
  r.resampled = resample_rigid(moving, fixed, r.pose);
  return r;
}

}  // namespace pmc::recon
