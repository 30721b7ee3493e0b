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

  bool baked() const { return moved_.has_value(); }
  // What to simulate: the given plans and phantom, or the baked ones (identity line poses).
  const std::vector<const ScanPlan*>& plans() const { return plans_; }
  const phantoms::Phantom& phantom() const { return moved_ ? *moved_ : phantom_; }
  // The fine grid the plans need in this frame (what choose_fine_grid picks, gradnl margin
  // included), and in the object frame (the same unless baked).
  const phantoms::Grid3& need() const { return need_; }
  const phantoms::Grid3& object_frame_need() const { return object_need_; }
  // options.fine_grid if set (checked against need()), else need().
  phantoms::Grid3 grid(const EngineOptions& options) const;

 private:
  const phantoms::Phantom& phantom_;
  std::optional<phantoms::Phantom> moved_;
  std::vector<ScanPlan> baked_plans_;
  std::vector<const ScanPlan*> plans_;
  phantoms::Grid3 need_, object_need_;
  double margin_mm_ = 0;  // the grid margin in this frame (widened under gradnl)
};

}  // namespace pmc::seqsim::detail
