#pragma once
// Rigid and translation-only registration of two images in the SCANNER frame S (ITK 5 v4 inside;
// ITK's LPS physical space never leaves recon/src).
//
// Result convention: the object's motion from FIXED to MOVING, x_moving = R·x_fixed + t, in scanner
// millimetres — a point of the object at x in the fixed image is at R·x + t in the moving image.
#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "pmc/recon/image.hpp"

namespace pmc::recon {

enum class RegistrationMode { kRigid, kTranslation };
enum class RegistrationMetric { kMeanSquares, kMattesMutualInformation };
// kFull: every voxel of each level's grid. kRegular: at full-resolution levels (shrink 1) only
// every `regular_stride`-th voxel per axis (a fixed lattice, no random jitter: deterministic and
// unbiased); coarser levels are already small and keep every voxel.
enum class RegistrationSampling { kFull, kRegular };
// Which fixed voxels the metric visits. kObject: those within mask_margin_mm of the object
// (fixed > 10 % of its maximum) — background far from the object carries no alignment signal
// for same-contrast pairs. kWholeImage: all of them.
enum class RegistrationRegion { kObject, kWholeImage };

// How the optimizer weighs parameters against each other. kPhysicalShift: ITK's
// RegistrationParameterScalesFromPhysicalShift. kGaussNewtonDiagonal: Σ(∇I·∂T/∂p)² over the fixed
// image — needed when one rotation is weakly constrained (roll about an elongated object's axis).
// Both keep the physical-shift step length.
enum class RegistrationScales { kPhysicalShift, kGaussNewtonDiagonal };

// Intensity preprocessing, applied alike to both images before the moments initialisation and the
// metric. kFlatten divides each image by its own masked local mean (Gaussian flatten_sigma_mm, on a
// coarse grid): a smooth multiplicative field fixed in the scanner frame — receive-coil
// sum-of-squares shading, B1+ — otherwise pulls mean squares towards zero motion
// (docs/registration.md). The Gaussian is flatten_sigma_voxels × the largest voxel spacing: small
// enough to take out a field that varies over the object, several voxels wide so that its sampled
// kernel is still ~isotropic (it must commute with the rotation; 1.4×1.4×4 mm voxels at σ = 4 mm
// lose 0.2°).
enum class RegistrationIntensity { kAsIs, kFlatten };

struct RegistrationSettings {
  RegistrationMode mode = RegistrationMode::kRigid;
  RegistrationMetric metric = RegistrationMetric::kMeanSquares;
  RegistrationSampling sampling = RegistrationSampling::kRegular;
  std::array<int, 3> regular_stride{2, 2, 1};  // kRegular, full-resolution levels only
  RegistrationRegion region = RegistrationRegion::kObject;
  double mask_margin_mm = 3.0;
  RegistrationScales scales = RegistrationScales::kGaussNewtonDiagonal;
  RegistrationIntensity intensity = RegistrationIntensity::kAsIs;
  double flatten_sigma_voxels = 3.0;
  // Each pass re-masks the object on the flattened image (> 0.5 of its local mean), so parts
  // darker than 10 % of the maximum join the local mean; the first mask is > 10 % of the maximum.
  int flatten_passes = 3;
  int mattes_bins = 50;
  int threads = 2;  // ITK work units for the metric and the optimizer
  // Per level, coarse to fine. Shrink factors count voxels of the finest in-plane spacing: an axis
  // with coarser voxels is shrunk less (0.7×0.7×4 mm at shrink 4 → 2.8×2.8×4 mm). Each level is
  // smoothed, then subsampled, once.
  std::vector<int> shrink_factors{4, 2, 1};
  // Gaussian sigmas in voxels of the finest spacing (physical sigma = value × min spacing); an
  // axis whose voxels exceed 4 σ is not smoothed.
  std::vector<double> smoothing_sigmas_voxels{2.0, 1.0, 0.0};
  // RegularStepGradientDescent: the default relaxation 0.5 stops too early (docs/registration.md).
  double relaxation = 0.9;
  // Steps are set in image shift, per level: the level's first step moves voxels by at most
  // first_step_mm (learning rate estimated from physical-shift scales); the level ends when the
  // relaxed step would move them by less than min_step_mm, or after max_iterations_per_level.
  // The coarse levels do the work; the finest level starts small and only polishes.
  std::vector<double> first_step_mm{1.0, 0.3, 0.1};
  std::vector<double> min_step_mm{0.05, 0.02, 0.01};
  double gradient_tolerance =
      0;  // on the scaled gradient, whose units depend on the scales: 0 = off
  int max_iterations_per_level = 300;
  // Outlier-robust refinement: after the plain registration, voxels whose residual exceeds
  // robust_cutoff × (1.4826·MAD) — Tukey's biweight zero-weight point at 4.685 — are outliers;
  // they, dilated by twice the largest voxel spacing, are left out of the samples and the whole
  // pyramid is re-run from the current pose; repeated robust_passes times. 0 = off. Residuals below
  // robust_floor × max(fixed) are never outliers: without noise the MAD is tiny and would otherwise
  // reject the object's edges, which carry the alignment.
  int robust_passes = 0;
  double robust_cutoff = 4.685;
  double robust_floor = 0.3;
};

// x_moving = R_scanner·x_fixed + t_scanner_mm.
struct RigidPose {
  Eigen::Matrix3d R_scanner = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t_scanner_mm = Eigen::Vector3d::Zero();
};

// Angle in [0, 180] degrees, unit axis (scanner frame; (1,0,0) for the identity) and the
// quaternion w-first with w ≥ 0 of a rotation matrix.
struct AxisAngle {
  double angle_deg = 0;
  Eigen::Vector3d axis = Eigen::Vector3d::UnitX();
  std::array<double, 4> quaternion_wxyz{1, 0, 0, 0};
};
AxisAngle axis_angle_of(const Eigen::Matrix3d& R);

struct RegistrationResult {
  RigidPose pose;
  AxisAngle rotation;
  Eigen::Vector3d translation_mm = Eigen::Vector3d::Zero();  // = pose.t_scanner_mm
  double final_metric = 0;
  int iterations = 0;  // summed over levels and robust passes
  std::string stop_condition;
  Image3 resampled;  // moving resampled onto the fixed grid (trilinear; 0 outside)
};

// Registers moving onto fixed. Initialisation: centred, by image moments (never the true pose).
// Throws pmc::Error: bad input for empty/mismatched images or settings, runtime for ITK failures.
RegistrationResult register_images(const Image3& fixed, const Image3& moving,
                                   const RegistrationSettings& settings = {});

// JSON: angle_deg, axis [x,y,z], quaternion [w,x,y,z] (w ≥ 0), translation_mm [x,y,z] (scanner
// frame, x_moving = R·x_fixed + t) plus mode, iterations, final_metric, stop_condition.
std::string registration_json(const RegistrationResult& r, RegistrationMode mode);
// Writes registration_json to path via path + ".partial", renamed when complete; pmc::Error
// (runtime) naming the path on failure.
void write_registration_json(const RegistrationResult& r, RegistrationMode mode,
                             const std::string& path);

// out(x) = moving(R·x + t) at each voxel x of grid: the moving image brought back onto the fixed
// grid. Trilinear, 0 outside moving.
Image3 resample_rigid(const Image3& moving, const Image3& grid, const RigidPose& pose);

}  // namespace pmc::recon
