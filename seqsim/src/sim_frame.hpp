#pragma once
// The frame a simulation is discretised in (docs/engine.md, "Static pose baked into the phantom").
// Normally the object frame: the plans and the phantom as given. When every line of every plan has
// one pose (A, d) — bitwise — the phantom moved rigidly into that pose, transformed(phantom, A,
// (I − A)c + d), with every line's pose the identity, is the same physics (coils, B1, slab and shim
// act at x_S; b = Aᵀb̂0 becomes b̂0 for the moved phantom) on another grid: its k_O = G·P·k_L is
// axis-aligned when G = I. The engine bakes the pose in exactly when
// EngineAccuracy::bake_static_pose is set and the baked fine grid has fewer voxels than the
// object-frame one: one rule, applied by make_engine_plan (EnginePlan::baked, hence the dry run's
// cost model).
//
// The first pose's frame (EngineAccuracy::first_pose_frame), otherwise: when every plan's first
// line has one rotation R0 (bitwise) other than the identity, and one rotation centre c, the
// phantom rotated about c by R0 with every line's rotation A·R0ᵀ (its translation and G unchanged)
// is the same physics, discretised in the frame of the object at its first pose: a scan corrected
// with the true pose then reads k_O = k_L (the separable path), and every scan that starts at R0 —
// still, corrected or not — shares the frame (EnginePlan::first_pose_frame). Not when every readout
// is along the object's x axis and would not be in that frame (G = A: k_O = k_L already), nor on a
// given fine grid (EngineAccuracy::fine_grid is in the object frame).
#include <optional>
#include <vector>

#include "pmc/phantoms/phantom.hpp"
#include "pmc/phantoms/scanner.hpp"
#include "pmc/seqsim/engine.hpp"

namespace pmc::seqsim::detail {

// The first plan with every plan's lines appended: what the fine grid is chosen from.
ScanPlan lines_of_all(const std::vector<const ScanPlan*>& plans);

class SimFrame {
 public:
  SimFrame(const std::vector<const ScanPlan*>& plans, const phantoms::Phantom& phantom,
           const phantoms::ScannerGeometry& scanner, const EngineOptions& options);
  SimFrame(const SimFrame&) = delete;
  SimFrame& operator=(const SimFrame&) = delete;

  bool baked() const { return frame_ == Frame::baked; }
  bool first_pose() const { return frame_ == Frame::first_pose; }
  // What to simulate: the given plans and phantom, or the moved ones (baked: identity line poses;
  // first pose: every rotation times R0ᵀ).
  const std::vector<const ScanPlan*>& plans() const { return plans_; }
  const phantoms::Phantom& phantom() const { return moved_ ? *moved_ : phantom_; }
  // The fine grid the plans need in this frame (what choose_fine_grid picks, gradnl margin
  // included), and in the object frame (the same in the object frame).
  const phantoms::Grid3& need() const { return need_; }
  const phantoms::Grid3& object_frame_need() const { return object_need_; }
  // options.fine_grid if set (checked against need()), else need().
  phantoms::Grid3 grid(const EngineOptions& options) const;

 private:
  enum class Frame { object, baked, first_pose };
  Frame frame_ = Frame::object;
  const phantoms::Phantom& phantom_;
  std::optional<phantoms::Phantom> moved_;
  std::vector<ScanPlan> moved_plans_;
  std::vector<const ScanPlan*> plans_;
  phantoms::Grid3 need_, object_need_;
  double margin_mm_ = 0;  // the grid margin in this frame (widened under gradnl)
};

}  // namespace pmc::seqsim::detail
