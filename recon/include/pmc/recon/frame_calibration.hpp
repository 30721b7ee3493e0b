#pragma once
// The rotation X between a tracker's reference frame and the gradient frame, fitted from pairs of
// relative rotations: the tracker's B_i and the registration's A_i = X·B_i·Xᵀ (the rotation part of
// hand–eye calibration, AX = XB). Closed form: Kabsch/SVD on the rotation vectors (log maps),
// β_i = X·α_i, with the determinant fixed. docs/frame-calibration.md.
// Quaternions are Hamilton, w-first in every file (Eigen stores xyzw).
#include <Eigen/Geometry>
#include <string>
#include <vector>

namespace pmc::recon {

// One calibration pair: the tracker's relative rotation and the registration's over one move.
struct RotationPair {
  Eigen::Quaterniond sensor = Eigen::Quaterniond::Identity();  // B_i
  Eigen::Quaterniond reg = Eigen::Quaterniond::Identity();     // A_i
};

// Conditioning: every rotation at least this large (its axis is defined) ...
inline constexpr double kFrameMinPairAngleDeg = 1.0;
// ... and two pairs whose sensor axes, as lines, differ by at least this much (one axis leaves X
// free to turn about it).
inline constexpr double kFrameMinAxisSpreadDeg = 5.0;

struct FrameFit {
  Eigen::Quaterniond x = Eigen::Quaterniond::Identity();  // A = X·B·Xᵀ; w ≥ 0
  std::vector<double> residual_deg;  // per pair: ‖log(A_i·(X·B_i·Xᵀ)ᵀ)‖
  double rms_deg = 0, max_deg = 0;
  double axis_spread_deg = 0;  // the largest angle between two pairs' sensor axes (as lines)
};

// The rotation vector (log map) of q, radians, for the shorter rotation (angle in [0, π]).
Eigen::Vector3d rotation_vector(const Eigen::Quaterniond& q);
// ‖log(A·(X·B·Xᵀ)ᵀ)‖ in degrees.
double frame_residual_deg(const Eigen::Quaterniond& x, const RotationPair& p);
// Throws pmc::Error (bad input), one line, when the pairs do not determine X: fewer than two, a
// rotation below kFrameMinPairAngleDeg, or axes within kFrameMinAxisSpreadDeg of parallel.
FrameFit fit_frame(const std::vector<RotationPair>& pairs);

// PAIRS.csv: header `sensor_qw,sensor_qx,sensor_qy,sensor_qz,reg_qw,reg_qx,reg_qy,reg_qz`, then one
// pair per row. Unit quaternions within 1e-3 (normalised on reading). Errors name file, row,
// field, value and what was expected (pmc::Error, bad input).
inline constexpr const char* kPairsHeader =
    "sensor_qw,sensor_qx,sensor_qy,sensor_qz,reg_qw,reg_qx,reg_qy,reg_qz";
std::vector<RotationPair> read_pairs(const std::string& path);
void write_pairs(const std::string& path, const std::vector<RotationPair>& pairs);

// FRAME.txt: one line `qw qx qy qz` (X), comment lines starting with '#', blank lines.
Eigen::Quaterniond read_frame(const std::string& path);
// X and, as comments, the fit's residuals (fit.x is written).
void write_frame(const std::string& path, const FrameFit& fit);

}  // namespace pmc::recon
