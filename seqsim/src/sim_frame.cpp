#include "sim_frame.hpp"

#include <algorithm>
#include <cstdio>

#include "gradnl_warp.hpp"
#include "pmc/core/error.hpp"
#include "pmc/seqsim/fine_object.hpp"
#include "separable.hpp"

namespace pmc::seqsim {

namespace {

std::string vec_text(const Eigen::Vector3d& v) {
  char b[96];
  std::snprintf(b, sizeof b, "(%.4g, %.4g, %.4g)", v.x(), v.y(), v.z());
  return b;
}

// `given` serves where `need` does: the frame's axes, no coarser, and its voxel centres span
// [lo, hi] (the object's box with its margin).
void check_fine_grid(const phantoms::Grid3& given, const phantoms::Grid3& need,
                     const Eigen::Vector3d& need_lo, const Eigen::Vector3d& need_hi) {
  if (!given.direction.isApprox(Eigen::Matrix3d::Identity(), 1e-12))
    throw bad_input("engine: fine_grid must have the object frame's axes (direction = identity)");
  const Eigen::Vector3d lo = given.origin_mm,
                        hi = given.position_mm(given.n[0] - 1, given.n[1] - 1, given.n[2] - 1);
  const double tol = 1e-6;
  for (int a = 0; a < 3; ++a) {
    if (given.spacing_mm[a] > need.spacing_mm[a] * (1 + 1e-9))
      throw bad_input("engine: fine_grid spacing " + vec_text(given.spacing_mm) +
                      " mm is coarser than the " + vec_text(need.spacing_mm) +
                      " mm the plan's k needs");
    if (lo[a] > need_lo[a] + tol || hi[a] < need_hi[a] - tol)
      throw bad_input("engine: fine_grid spans " + vec_text(lo) + " to " + vec_text(hi) +
                      " mm but the object needs " + vec_text(need_lo) + " to " + vec_text(need_hi) +
                      " mm");
  }
}

// The one pose (and rotation centre) every line of every plan has, bitwise, if there is one.
const phantoms::Pose* static_pose(const std::vector<const ScanPlan*>& plans) {
  const ScanPlan& first = *plans.front();
  const phantoms::Pose& p0 = first.lines.front().pose;
  for (const ScanPlan* plan : plans) {
    if (!(plan->centre_mm == first.centre_mm)) return nullptr;
    for (const LinePlan& l : plan->lines)
      if (!(l.pose.q_scanner_from_object.coeffs() == p0.q_scanner_from_object.coeffs()) ||
          !(l.pose.d_mm == p0.d_mm))
        return nullptr;
  }
  return &p0;
}

// The rotation of the first line of every plan, bitwise the same with one rotation centre, if
// there is one.
const Eigen::Quaterniond* first_rotation(const std::vector<const ScanPlan*>& plans) {
  const ScanPlan& first = *plans.front();
  const Eigen::Quaterniond& q0 = first.lines.front().pose.q_scanner_from_object;
  for (const ScanPlan* plan : plans)
    if (!(plan->centre_mm == first.centre_mm) ||
        !(plan->lines.front().pose.q_scanner_from_object.coeffs() == q0.coeffs()))
      return nullptr;
  return &q0;
}

std::vector<const ScanPlan*> pointers(const std::vector<ScanPlan>& plans) {
  std::vector<const ScanPlan*> out;
  out.reserve(plans.size());
  for (const ScanPlan& p : plans) out.push_back(&p);
  return out;
}

struct Need {
  phantoms::Grid3 grid;
  double margin_mm = 0;
};

// choose_fine_grid over every plan's lines; under gradnl the margin must hold the apparent
// (displaced) object.
Need need_of(const std::vector<const ScanPlan*>& plans, const phantoms::Phantom& phantom,
             const phantoms::ScannerGeometry& scanner, const EngineOptions& o) {
  const ScanPlan extent = detail::lines_of_all(plans);
  EngineOptions grid_options = o;
  if (o.physics.effects.gradnl)
    grid_options.accuracy.margin_mm =
        std::max(o.accuracy.margin_mm,
                 detail::gradnl_reach_mm(extent, phantom, scanner) + o.accuracy.max_spacing_mm);
  return {choose_fine_grid(extent, phantom, grid_options), grid_options.accuracy.margin_mm};
}

}  // namespace

namespace detail {

SimFrame::SimFrame(const std::vector<const ScanPlan*>& plans, const phantoms::Phantom& phantom,
                   const phantoms::ScannerGeometry& scanner, const EngineOptions& o)
    : phantom_(phantom), plans_(plans) {
  if (plans.empty()) throw internal_error("engine: a plan of no scan plans");
  for (const ScanPlan* p : plans)
    if (!p || p->lines.empty()) throw internal_error("engine: the scan plan has no lines");
  const Need plain = need_of(plans, phantom, scanner, o);
  need_ = object_need_ = plain.grid;
  margin_mm_ = plain.margin_mm;
  const Eigen::Vector3d& c = plans.front()->centre_mm;
  auto adopt = [&](phantoms::Phantom&& moved, std::vector<ScanPlan>&& moved_plans, Need&& need) {
    moved_ = std::move(moved);
    moved_plans_ = std::move(moved_plans);
    plans_.clear();
    for (const ScanPlan& p : moved_plans_) plans_.push_back(&p);
    need_ = need.grid;
    margin_mm_ = need.margin_mm;
  };
  if (const phantoms::Pose* pose = o.accuracy.bake_static_pose ? static_pose(plans) : nullptr) {
    // The same rotation and shift as VoxelPhysics::frame: x_S = A·x_O + (c − A·c + d).
    const Eigen::Matrix3d A = pose->q_scanner_from_object.normalized().toRotationMatrix();
    phantoms::Phantom moved = phantoms::transformed(phantom, A, c - A * c + pose->d_mm);
    std::vector<ScanPlan> baked;
    baked.reserve(plans.size());
    for (const ScanPlan* p : plans) {
      baked.push_back(*p);
      for (LinePlan& l : baked.back().lines) l.pose = phantoms::Pose{};
    }
    Need b = need_of(pointers(baked), moved, scanner, o);
    // Not when it gains nothing, e.g. G = A: k_O is axis-aligned already.
    if (b.grid.size() < plain.grid.size()) {
      adopt(std::move(moved), std::move(baked), std::move(b));
      frame_ = Frame::baked;
      return;
    }
  }
  // A given fine grid is in the object frame (common_grid picks it so).
  if (!o.accuracy.first_pose_frame || o.accuracy.fine_grid) return;
  const Eigen::Quaterniond* q0 = first_rotation(plans);
  if (!q0 || q0->vec() == Eigen::Vector3d::Zero()) return;  // none shared, or the identity
  // x_O' = R0·(x_O − c) + c: every line's x_S = A·x_O + (I − A)c + d = A'·x_O' + (I − A')c + d
  // with A' = A·R0ᵀ, the translation d unchanged.
  const Eigen::Quaterniond r0 = q0->normalized();
  const Eigen::Matrix3d R0 = r0.toRotationMatrix();
  std::vector<ScanPlan> rotated;
  rotated.reserve(plans.size());
  for (const ScanPlan* p : plans) {
    rotated.push_back(*p);
    for (LinePlan& l : rotated.back().lines)
      l.pose.q_scanner_from_object = l.pose.q_scanner_from_object.normalized() * r0.conjugate();
  }
  phantoms::Phantom moved = phantoms::transformed(phantom, R0, c - R0 * c);
  // Not when it would lose the separable path (G = A at a rotated pose: k_O = k_L in the object
  // frame, R0·k_L in this one).
  if (o.accuracy.separable_lines && lines_along_object_x(plans) &&
      !lines_along_object_x(pointers(rotated)))
    return;
  Need b = need_of(pointers(rotated), moved, scanner, o);
  adopt(std::move(moved), std::move(rotated), std::move(b));
  frame_ = Frame::first_pose;
}

phantoms::Grid3 SimFrame::grid(const EngineOptions& o) const {
  if (!o.accuracy.fine_grid) return need_;
  // The chosen grid itself is centred FFT-style (voxel n/2 at the centre), so it may fall short of
  // the margin by up to one voxel on one side: ask the same of the given grid.
  const Eigen::AlignedBox3d box = phantom().bounds_mm();
  const Eigen::Vector3d margin = Eigen::Vector3d::Constant(margin_mm_) - need_.spacing_mm;
  check_fine_grid(*o.accuracy.fine_grid, need_, box.min() - margin, box.max() + margin);
  return *o.accuracy.fine_grid;
}

}  // namespace detail

CommonGrid common_grid(const std::vector<const ScanPlan*>& plans, const phantoms::Phantom& phantom,
                       const phantoms::ScannerGeometry& scanner, const EngineOptions& o) {
  // In the object frame (or baked): a scan given the grid does not take the first pose's frame.
  EngineOptions object_frame = o;
  object_frame.accuracy.first_pose_frame = false;
  const detail::SimFrame frame(plans, phantom, scanner, object_frame);
  return {frame.grid(object_frame), frame.baked()};
}

namespace detail {

ScanPlan lines_of_all(const std::vector<const ScanPlan*>& plans) {
  ScanPlan u = *plans.front();
  for (size_t j = 1; j < plans.size(); ++j)
    u.lines.insert(u.lines.end(), plans[j]->lines.begin(), plans[j]->lines.end());
  return u;
}

}  // namespace detail

}  // namespace pmc::seqsim
