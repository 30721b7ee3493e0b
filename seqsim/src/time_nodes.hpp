#pragma once
// Time nodes: the scanner-frame effect weights (coils, B1, slab, shim, B0 orientation) are evaluated
// at poses of a few lines, the nodes, placed greedily along acquisition time; a line between nodes
// i and i+1 takes (1−λ)·s_i + λ·s_{i+1}, λ its time fraction, where s_i are its samples gathered from
// node i's weighted bases. The rigid motion itself is exact per line (k_O = Aᵀ k_S and the phase).
// A new node is placed when the pose has moved more than the spacing from the last node, or where
// the pose interpolated linearly in time between two nodes would miss a line's true pose by more
// than the tolerance (the start and end of a step, the turning points of an oscillation).
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <vector>

#include "pmc/seqsim/scan_plan.hpp"

namespace pmc::seqsim::detail {

struct NodeRule {
  double spacing_deg, spacing_mm;      // largest pose change between neighbouring nodes
  double tolerance_deg, tolerance_mm;  // largest miss of the linear-in-time pose between them
};

inline double angle_between(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  const Eigen::Quaterniond d = a.conjugate() * b;
  return 2 * std::atan2(d.vec().norm(), std::abs(d.w()));
}

// True when every line strictly between lines a and b is within tolerance of the pose interpolated
// linearly in time (slerp, lerp) between them.
inline bool interpolates(const ScanPlan& plan, int a, int b, const NodeRule& r) {
  const LinePlan &la = plan.lines[size_t(a)], &lb = plan.lines[size_t(b)];
  const double span = lb.t_echo_s - la.t_echo_s, tol_rad = r.tolerance_deg * M_PI / 180;
  const Eigen::Quaterniond qa = la.pose.q_scanner_from_object.normalized(),
                           qb = lb.pose.q_scanner_from_object.normalized();
  for (int l = a + 1; l < b; ++l) {
    const LinePlan& ll = plan.lines[size_t(l)];
    const double lambda = span > 0 ? (ll.t_echo_s - la.t_echo_s) / span : 0.0;
    const Eigen::Quaterniond q = qa.slerp(lambda, qb);
    const Eigen::Vector3d d = (1 - lambda) * la.pose.d_mm + lambda * lb.pose.d_mm;
    if (angle_between(q, ll.pose.q_scanner_from_object.normalized()) > tol_rad ||
        (d - ll.pose.d_mm).norm() > r.tolerance_mm)
      return false;
  }
  return true;
}

// Line indices of the nodes, increasing, first and last line included (one node without pose
// dependence: the whole scan shares one set of weights).
inline std::vector<int> make_time_nodes(const ScanPlan& plan, const NodeRule& r, bool pose_dependent) {
  const int n = int(plan.lines.size());
  std::vector<int> nodes{0};
  if (!pose_dependent || n <= 1) return nodes;
  if (interpolates(plan, 0, n - 1, r) && angle_between(plan.lines.front().pose.q_scanner_from_object.normalized(),
                                                        plan.lines.back().pose.q_scanner_from_object.normalized()) <=
                                             r.tolerance_deg * M_PI / 180 &&
      (plan.lines.back().pose.d_mm - plan.lines.front().pose.d_mm).norm() <= r.tolerance_mm)
    return nodes;  // (nearly) stationary: one set of weights
  const double spacing_rad = r.spacing_deg * M_PI / 180;
  for (int i = 0; i < n - 1;) {
    const phantoms::Pose& p0 = plan.lines[size_t(i)].pose;
    int far = i + 1;  // the last line within the spacing of node i (at least the next line)
    while (far + 1 < n) {
      const phantoms::Pose& p = plan.lines[size_t(far + 1)].pose;
      if (angle_between(p0.q_scanner_from_object.normalized(), p.q_scanner_from_object.normalized()) > spacing_rad ||
          (p.d_mm - p0.d_mm).norm() > r.spacing_mm)
        break;
      ++far;
    }
    // Largest end ≤ far whose linear interpolation holds (bisection: the result always holds).
    int lo = i + 1, hi = far;
    if (!interpolates(plan, i, hi, r)) {
      while (hi - lo > 1) {
        const int mid = lo + (hi - lo) / 2;
        (interpolates(plan, i, mid, r) ? lo : hi) = mid;
      }
    } else {
      lo = hi;
    }
    nodes.push_back(lo);
    i = lo;
  }
  return nodes;
}

}  // namespace pmc::seqsim::detail
