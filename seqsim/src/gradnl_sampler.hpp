#pragma once
// The analytic phantom sampled on affinely mapped voxels: voxel v's sub-samples sit at
// centre + M·δ (δ the regular ss³ sub-sample offsets of the fine grid, mm), so a voxel of the
// apparent (warped) object is rasterised from the continuous description at its pulled-back
// positions — no resampling of the sharp raster, so no blur. Same partial-volume rule, painter
// order and texture as phantoms::rasterize; candidate primitives are selected per block of voxels
// and refined per voxel (an affine cell is the convex hull of its 8 corners, so "all corners
// inside a convex primitive" means the whole cell is).
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

#include "pmc/phantoms/phantom.hpp"

namespace pmc::seqsim::detail {

struct MappedVoxel {
  Eigen::Vector3d centre_mm;  // object frame
  Eigen::Matrix3d M;          // object-frame cell: offset δ (mm, regular grid) ↦ M·δ
};

class MappedSampler {
 public:
  MappedSampler(const phantoms::Phantom& phantom, std::vector<double> tissue_values,
                const Eigen::Vector3d& h_mm, int supersample);
  // Primitives whose bounds meet `region` (object frame), in painter order.
  void select(const Eigen::AlignedBox3d& region, std::vector<int>& cand) const;
  // Half extents (mm per axis) of the cell of M: the box around centre that holds the voxel.
  Eigen::Vector3d half_extent(const Eigen::Matrix3d& M) const;
  // Mean value over the cell's sub-samples (texture included) and the label at its centre.
  void sample(const MappedVoxel& v, const std::vector<int>& cand, std::vector<int>& list,
              double& value, int& label) const;

 private:
  struct Prim {
    Eigen::Matrix3d to_unit;  // diag(1/a)·Rᵀ
    Eigen::Vector3d centre;
    phantoms::ShapeKind kind;
    int tissue;
    double amplitude, inv_min_semi;
    Eigen::AlignedBox3d box;
  };
  static bool inside(const Prim& p, const Eigen::Vector3d& x);
  bool textured(int label) const;
  double texture(int label, const Eigen::Vector3d& x) const;
  double sub_sample(const std::vector<int>& list, int base_label, double base_sum,
                    const Eigen::Vector3d& x) const;

  const phantoms::Phantom& phantom_;
  std::vector<double> values_;
  std::vector<Prim> prims_;
  std::vector<Eigen::Vector3d> offsets_;    // ss³ sub-sample offsets (mm) on the regular grid
  std::array<Eigen::Vector3d, 8> corners_;  // voxel corner offsets (mm)
};

}  // namespace pmc::seqsim::detail
