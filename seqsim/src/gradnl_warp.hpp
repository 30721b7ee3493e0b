#pragma once
// Gradient nonlinearity (effect `gradnl`, docs/engine.md). The gradients encode y_S = x_S + D(x_S)
// instead of x_S (D = ScannerGeometry::gradnl_displacement_mm, scanner fixed), so at a pose (A,
// shift) the engine sees the apparent object: the weighted object pushed forward by
// x_O ↦ y_O = x_O + Aᵀ·D(A·x_O + shift), its density divided by the Jacobian (signal conserved).
// It depends on the pose, so it is rebuilt per time node, on the same fine grid: each voxel y is
// pulled back (x = y − AᵀD(A·x + shift), fixed-point iterations) and the ANALYTIC phantom is
// rasterised on the pulled-back cell (affine per voxel: the local inverse Jacobian), with
// the label at the pulled-back centre, the dipole maps interpolated there and the origin offset
// x − y kept, so that coils, B1, slab and shim act at the signal's TRUE scanner position.
#include <optional>
#include <vector>

#include "gradnl_sampler.hpp"
#include "pmc/seqsim/fine_object.hpp"

namespace pmc::seqsim::detail {

// Largest |D| over the phantom's bounding-box corners at every pose of the plan: the fine grid's
// margin must hold the apparent object.
double gradnl_reach_mm(const ScanPlan& plan, const phantoms::Phantom& phantom,
                       const phantoms::ScannerGeometry& scanner);

class GradnlWarp {
 public:
  // base: the physics on the unwarped fine object (its per-scan tables are shared, not rebuilt).
  GradnlWarp(const VoxelPhysics& base, const phantoms::Phantom& phantom,
             const phantoms::ScannerGeometry& scanner, const Protocol& protocol, int threads);
  GradnlWarp(const GradnlWarp&) = delete;
  GradnlWarp& operator=(const GradnlWarp&) = delete;
  // The physics on the apparent object at pose f (valid until the next call).
  const VoxelPhysics& at(const PoseFrame& f);

 private:
  struct Pullback {
    Eigen::Vector3d x_mm;  // object frame, where the signal encoded at y comes from
    Eigen::Matrix3d M;     // ∂x/∂y (object frame)
  };
  Pullback pull_back(const Eigen::Vector3d& y_mm, const PoseFrame& f) const;
  void run_block(int block, const PoseFrame& f, std::vector<int>& cand, std::vector<int>& scratch);
  void fill_voxel(std::size_t v, const Pullback& pb, const std::vector<int>& cand,
                  std::vector<int>& scratch);

  const VoxelPhysics& base_;
  const phantoms::ScannerGeometry& scanner_;
  int threads_;
  MappedSampler sampler_;
  FineObject apparent_;
  std::optional<VoxelPhysics> view_;
};

}  // namespace pmc::seqsim::detail
