#include "pmc/seqsim/scan_plan.hpp"

namespace pmc::seqsim {

TrTiming tr_timing(const Protocol& p, int tr) {
  const double t_start = tr * p.tr_ms * 1e-3;
  return {tr, t_start, t_start + p.te_ms * 1e-3};
}

ScanPlan plan_scan(const Protocol& protocol, const phantoms::Trajectory& motion,
                   OrientationSource& source) {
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
