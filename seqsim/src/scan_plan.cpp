#include "pmc/seqsim/scan_plan.hpp"

#include "pmc/core/error.hpp"

namespace pmc::seqsim {

TrTiming tr_timing(const Protocol& p, int tr) {
  const double t_start = tr * p.tr_ms * 1e-3;
  return {tr, t_start, t_start + p.te_ms * 1e-3};
}

void check_dof(int dof, const OrientationSource& source) {
  if (dof != 3 && dof != 6)
    throw internal_error("plan_scan: dof " + std::to_string(dof) + " is not 3 or 6");
  if (dof == 6 && !source.six_dof())
    throw bad_input("--dof 6: the correction '" + source.name() +
                    "' gives rotations only (6 needs truth or a 6-DOF tracker kind)");
}

ScanPlan plan_scan(const Protocol& protocol, const phantoms::Trajectory& motion,
                   OrientationSource& source, int dof) {
  check_dof(dof, source);
  ScanPlan plan{protocol, motion.centre_mm(), {}};
  plan.lines.resize(size_t(protocol.n_lines()));
  for (int tr = 0; tr < protocol.n_lines(); ++tr) {
    LinePlan& l = plan.lines[size_t(tr)];
    const TrTiming timing = tr_timing(protocol, tr);
    l.tr = tr;
    protocol.line_indices(tr, l.phase, l.partition);
    l.t_echo_s = timing.t_echo_s;
    l.pose = motion.at(timing.t_echo_s);
    l.G = source.rotation(timing).normalized().toRotationMatrix();
    if (dof == 6) l.fov_shift_mm = source.shift_mm();
  }
  return plan;
}

ScanPlan plan_fixed(const Protocol& protocol, const phantoms::Pose& pose, const Eigen::Matrix3d& G,
                    const Eigen::Vector3d& centre_mm) {
  ScanPlan plan{protocol, centre_mm, {}};
  plan.lines.resize(size_t(protocol.n_lines()));
  for (int tr = 0; tr < protocol.n_lines(); ++tr) {
    LinePlan& l = plan.lines[size_t(tr)];
    l.tr = tr;
    protocol.line_indices(tr, l.phase, l.partition);
    l.t_echo_s = tr_timing(protocol, tr).t_echo_s;
    l.pose = pose;
    l.G = G;
  }
  return plan;
}

}  // namespace pmc::seqsim
