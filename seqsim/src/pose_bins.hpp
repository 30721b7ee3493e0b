#pragma once
// Pose bins: lines whose poses round to the same cell (rotation vector in steps of bin_rotation_deg,
// translation in steps of bin_translation_mm) share the scanner-frame effect weights, evaluated at
// the cell's centre pose. The rigid motion itself is never binned (k_O = Aᵀ k_S per line).
#include <map>
#include <tuple>
#include <vector>

#include "pmc/seqsim/scan_plan.hpp"

namespace pmc::seqsim::detail {

struct PoseBin {
  phantoms::Pose centre;
  std::vector<int> lines;
};

inline std::vector<PoseBin> make_pose_bins(const ScanPlan& plan, double rot_deg, double trans_mm, bool binned) {
  std::vector<PoseBin> bins;
  if (!binned) {
    bins.push_back({plan.lines.empty() ? phantoms::Pose{} : plan.lines.front().pose, {}});
    for (size_t i = 0; i < plan.lines.size(); ++i) bins.back().lines.push_back(int(i));
    return bins;
  }
  using Key = std::tuple<long, long, long, long, long, long>;
  std::map<Key, size_t> index;
  const double rs = rot_deg * M_PI / 180;
  for (size_t i = 0; i < plan.lines.size(); ++i) {
    const auto& pose = plan.lines[i].pose;
    const Eigen::AngleAxisd aa(pose.q_scanner_from_object.normalized());
    const Eigen::Vector3d rv = aa.axis() * aa.angle();
    long q[6];
    for (int a = 0; a < 3; ++a) {
      q[a] = std::lround(rv[a] / rs);
      q[3 + a] = std::lround(pose.d_mm[a] / trans_mm);
    }
    const Key key{q[0], q[1], q[2], q[3], q[4], q[5]};
    auto it = index.find(key);
    if (it == index.end()) {
      phantoms::Pose c;
      const Eigen::Vector3d rc(q[0] * rs, q[1] * rs, q[2] * rs);
      c.q_scanner_from_object = rc.norm() > 0 ? Eigen::Quaterniond(Eigen::AngleAxisd(rc.norm(), rc.normalized()))
                                              : Eigen::Quaterniond::Identity();
      c.d_mm = Eigen::Vector3d(q[3] * trans_mm, q[4] * trans_mm, q[5] * trans_mm);
      it = index.emplace(key, bins.size()).first;
      bins.push_back({c, {}});
    }
    bins[it->second].lines.push_back(int(i));
  }
  return bins;
}

}  // namespace pmc::seqsim::detail
