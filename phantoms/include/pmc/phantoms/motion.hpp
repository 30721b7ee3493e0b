#pragma once
// Rigid object motion in scan time (t = 0 is the first excitation).
//   x_S = A(t)·(x_O − c) + c + d(t),  A = R(q_scanner_from_object), c = centre_mm, d = d_mm.
// Quaternions are Hamilton, w-first in every file and API (Eigen stores xyzw internally).
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <string>
#include <vector>

namespace pmc::phantoms {

struct Pose {
  Eigen::Quaterniond q_scanner_from_object = Eigen::Quaterniond::Identity();
  Eigen::Vector3d d_mm = Eigen::Vector3d::Zero();
};

struct PoseSample {
  double t_s = 0;
  Pose pose;
};

class Trajectory {
 public:
  Trajectory() = default;
  Trajectory(std::vector<PoseSample> samples, Eigen::Vector3d centre_mm = Eigen::Vector3d::Zero());
  // Slerp for rotation, linear for translation; held constant before the first and after the last
  // row.
  Pose at(double t_s) const;
  const Eigen::Vector3d& centre_mm() const { return centre_mm_; }
  const std::vector<PoseSample>& samples() const { return samples_; }
  double duration_s() const;
  // Maps an object-frame point to the scanner frame at time t.
  Eigen::Vector3d to_scanner(const Eigen::Vector3d& x_object_mm, double t_s) const;

 private:
  std::vector<PoseSample> samples_;
  Eigen::Vector3d centre_mm_ = Eigen::Vector3d::Zero();
};

// CSV: header "t_s,qw,qx,qy,qz,dx_mm,dy_mm,dz_mm"; optional first comment "# centre_mm=X,Y,Z".
// Validation: finite numbers, |q| = 1 within 1e-3 (then renormalised), strictly increasing t_s.
// Errors are pmc::Error naming file, line, field and value.
Trajectory read_motion_csv(const std::string& path);
void write_motion_csv(const Trajectory& traj, const std::string& path);  // .partial then rename

// Built-in scenarios, timed for a scan of duration_s seconds. Throws on unknown names.
Trajectory make_scenario(const std::string& name, double duration_s, unsigned seed = 1);
std::vector<std::string> scenario_names();
// The scan length a scenario is designed for (fig8-*: 145.9 s, through-slab: 12 s, others
// 54.7 s); throws on unknown names.
double scenario_nominal_duration_s(const std::string& name);
std::string scenario_description(const std::string& name);  // one line, for `pmcsim motion --list`
// The pose's translation about the isocentre, mm, scanner frame: x_S = A·x_O + t, t = (I − A)·c + d
// for the rotation A about the pivot c and the displacement d (the FOV shift's t, CONVENTIONS.md).
inline Eigen::Vector3d translation_about_isocentre(const Pose& pose, const Eigen::Vector3d& c_mm) {
  return c_mm - pose.q_scanner_from_object.normalized().toRotationMatrix() * c_mm + pose.d_mm;
}

// Rotation vector (axis × angle, rad) of the shorter rotation of q, and back.
inline Eigen::Vector3d rotation_vector(const Eigen::Quaterniond& q) {
  const Eigen::Quaterniond p = q.w() < 0 ? Eigen::Quaterniond(-q.w(), -q.x(), -q.y(), -q.z()) : q;
  const double s = p.vec().norm();
  return s > 0 ? Eigen::Vector3d(2 * std::atan2(s, p.w()) / s * p.vec()) : Eigen::Vector3d::Zero();
}
inline Eigen::Quaterniond from_rotation_vector(const Eigen::Vector3d& r_rad) {
  const double a = r_rad.norm();
  return a > 0 ? Eigen::Quaterniond(Eigen::AngleAxisd(a, r_rad / a))
               : Eigen::Quaterniond::Identity();
}

// Default wobbler pivot of the moving scenarios: a few mm off the isocentre, as a real wobbler.
inline Eigen::Vector3d scenario_pivot_mm() { return {0.0, -3.0, 4.0}; }

}  // namespace pmc::phantoms
