#pragma once
// The TR loop's decisions, separate from the physics: per line, its encoding, its echo time, the
// object's true pose at that echo and the applied gradient rotation G. The engine then computes
// k-space for all lines (so a real-time loop can queue the physics to workers).
#include <Eigen/Core>
#include <vector>

#include "pmc/phantoms/motion.hpp"
#include "pmc/seqsim/orientation.hpp"
#include "pmc/seqsim/protocol.hpp"

namespace pmc::seqsim {

struct LinePlan {
  int tr = 0;
  int phase = 0;      // kspace_encode_step_1
  int partition = 0;  // kspace_encode_step_2
  double t_echo_s = 0;
  phantoms::Pose pose;                              // true pose at t_echo_s
  Eigen::Matrix3d G = Eigen::Matrix3d::Identity();  // applied gradient rotation (scanner frame)
  // The FOV shift Δ the sequence applied (scanner frame, mm; docs/engine.md, "FOV shift"): the
  // receiver demodulates by e^{+i2π k_S·Δ} and the slab is excited Δ·n̂ along its normal, so an
  // object at x_S = G·x_ref + Δ is seen as the reference object. Zero: no translation correction.
  Eigen::Vector3d fov_shift_mm = Eigen::Vector3d::Zero();
};

struct ScanPlan {
  Protocol protocol;
  Eigen::Vector3d centre_mm = Eigen::Vector3d::Zero();  // rotation centre of the motion
  std::vector<LinePlan> lines;                          // in TR order
};

TrTiming tr_timing(const Protocol& p, int tr);
// dof 6: every line also takes the source's FOV shift (throws pmc::Error unless source.six_dof():
// check_dof, which plan_scan calls first).
void check_dof(int dof, const OrientationSource& source);
ScanPlan plan_scan(const Protocol& protocol, const phantoms::Trajectory& motion,
                   OrientationSource& source, int dof = 3);
// Stationary plan with a fixed pose and fixed G for every line (tests, calibration).
ScanPlan plan_fixed(const Protocol& protocol, const phantoms::Pose& pose, const Eigen::Matrix3d& G,
                    const Eigen::Vector3d& centre_mm = Eigen::Vector3d::Zero());

}  // namespace pmc::seqsim
