#include "gradnl_warp.hpp"

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <string>

#include "parallel.hpp"
#include "pmc/core/error.hpp"

namespace pmc::seqsim::detail {
namespace {

constexpr int kBlock = 8;  // voxels per block edge: candidate primitives are chosen per block

// ∂D/∂x in the scanner frame by central differences (D is a cubic: the error is ~1e-9 of D').
Eigen::Matrix3d displacement_jacobian(const phantoms::ScannerGeometry& s,
                                      const Eigen::Vector3d& x_mm) {
  Eigen::Matrix3d J;
  constexpr double kStepMm = 0.5;
  for (int b = 0; b < 3; ++b) {
    const Eigen::Vector3d e = Eigen::Vector3d::Unit(b) * kStepMm;
    J.col(b) =
        (s.gradnl_displacement_mm(x_mm + e) - s.gradnl_displacement_mm(x_mm - e)) / (2 * kStepMm);
  }
  return J;
}

// Trilinear interpolation of a smooth map (the dipole fields) at an object-frame position.
float trilinear(const std::vector<float>& map, const phantoms::Grid3& g,
                const Eigen::Vector3d& x_mm) {
  const Eigen::Vector3d u =
      (g.direction.transpose() * (x_mm - g.origin_mm)).cwiseQuotient(g.spacing_mm);
  int i0[3];
  double w[3];
  for (int a = 0; a < 3; ++a) {
    i0[a] = std::clamp(int(std::floor(u[a])), 0, std::max(0, g.n[size_t(a)] - 2));
    w[a] = std::clamp(u[a] - i0[a], 0.0, 1.0);
  }
  double acc = 0;
  for (int c = 0; c < 8; ++c) {
    const int di = c & 1, dj = (c >> 1) & 1, dk = (c >> 2) & 1;
    const int i = std::min(i0[0] + di, g.n[0] - 1), j = std::min(i0[1] + dj, g.n[1] - 1),
              k = std::min(i0[2] + dk, g.n[2] - 1);
    const double wt = (di ? w[0] : 1 - w[0]) * (dj ? w[1] : 1 - w[1]) * (dk ? w[2] : 1 - w[2]);
    acc += wt * double(map[g.index(i, j, k)]);
  }
  return float(acc);
}

}  // namespace

double gradnl_reach_mm(const ScanPlan& plan, const phantoms::Phantom& phantom,
                       const phantoms::ScannerGeometry& scanner) {
  const Eigen::AlignedBox3d box = phantom.bounds_mm();
  if (box.isEmpty()) return 0;
  double reach = 0;
  for (const LinePlan& l : plan.lines) {
    const Eigen::Matrix3d A = l.pose.q_scanner_from_object.normalized().toRotationMatrix();
    const Eigen::Vector3d shift = plan.centre_mm - A * plan.centre_mm + l.pose.d_mm;
    for (int c = 0; c < 8; ++c)
      reach = std::max(
          reach,
          scanner.gradnl_displacement_mm(A * box.corner(Eigen::AlignedBox3d::CornerType(c)) + shift)
              .norm());
  }
  return reach;
}

GradnlWarp::GradnlWarp(const VoxelPhysics& base, const phantoms::Phantom& phantom,
                       const phantoms::ScannerGeometry& scanner, const Protocol& protocol,
                       int threads)
    : base_(base),
      scanner_(scanner),
      threads_(threads),
      sampler_(phantom, steady_state_values(phantom, protocol), base.object().grid.spacing_mm,
               base.object().supersample) {
  const FineObject& obj = base.object();
  apparent_.grid = obj.grid;
  apparent_.supersample = obj.supersample;
  apparent_.m0.assign(obj.grid.size(), 0.0f);
  apparent_.label.assign(obj.grid.size(), 0);
  apparent_.origin_offset_mm.assign(obj.grid.size(), Eigen::Vector3f::Zero());
  for (size_t q = 0; q < 6; ++q)
    if (!obj.dipole_ppm[q].empty()) apparent_.dipole_ppm[q].assign(obj.grid.size(), 0.0f);
  view_.emplace(base.with_object(apparent_));
}

GradnlWarp::Pullback GradnlWarp::pull_back(const Eigen::Vector3d& y_mm, const PoseFrame& f) const {
  // x = y − AᵀD(A·x + shift): a contraction while |∂D| < 1 (a few % for real gradients).
  Eigen::Vector3d x = y_mm;
  for (int it = 0; it < 30; ++it) {
    const Eigen::Vector3d next =
        y_mm - f.A.transpose() * scanner_.gradnl_displacement_mm(f.A * x + f.shift_mm);
    const double step = (next - x).norm();
    x = next;
    if (step < 1e-7) break;
  }
  const Eigen::Matrix3d forward =
      Eigen::Matrix3d::Identity() +
      f.A.transpose() * displacement_jacobian(scanner_, f.A * x + f.shift_mm) * f.A;
  const double det = forward.determinant();
  if (!(det > 0.2))
    throw bad_input("gradnl: gradnl_strength=" + std::to_string(scanner_.gradnl_strength) +
                    " mm folds the encoded image over near x_S=(" +
                    std::to_string((f.A * x + f.shift_mm).x()) + ", ...) mm (Jacobian " +
                    std::to_string(det) + "; expected a few mm at 100 mm)");
  return {x, forward.inverse()};
}

void GradnlWarp::fill_voxel(std::size_t v, const Pullback& pb, const std::vector<int>& cand,
                            std::vector<int>& scratch) {
  const phantoms::Grid3& g = apparent_.grid;
  double value = 0;
  int label = 0;
  sampler_.sample({pb.x_mm, pb.M}, cand, scratch, value, label);
  const double m = value * pb.M.determinant();  // density of the pushforward: signal conserved
  apparent_.m0[v] = float(m);
  apparent_.label[v] = std::uint16_t(label);
  const int i = int(v % size_t(g.n[0])), j = int((v / size_t(g.n[0])) % size_t(g.n[1])),
            k = int(v / (size_t(g.n[0]) * size_t(g.n[1])));
  apparent_.origin_offset_mm[v] = (pb.x_mm - g.position_mm(i, j, k)).cast<float>();
  if (m == 0) return;
  const FineObject& obj = base_.object();
  for (size_t q = 0; q < 6; ++q)
    if (!obj.dipole_ppm[q].empty())
      apparent_.dipole_ppm[q][v] = trilinear(obj.dipole_ppm[q], g, pb.x_mm);
}

void GradnlWarp::run_block(int block, const PoseFrame& f, std::vector<int>& cand,
                           std::vector<int>& scratch) {
  const phantoms::Grid3& g = apparent_.grid;
  const int nbx = (g.n[0] + kBlock - 1) / kBlock, nby = (g.n[1] + kBlock - 1) / kBlock;
  const int i0 = (block % nbx) * kBlock, j0 = ((block / nbx) % nby) * kBlock,
            k0 = (block / (nbx * nby)) * kBlock;
  const int i1 = std::min(g.n[0], i0 + kBlock), j1 = std::min(g.n[1], j0 + kBlock),
            k1 = std::min(g.n[2], k0 + kBlock);
  std::vector<Pullback> pbs;
  pbs.reserve(size_t(kBlock * kBlock * kBlock));
  Eigen::AlignedBox3d region;  // where the block's cells come from
  for (int k = k0; k < k1; ++k)
    for (int j = j0; j < j1; ++j)
      for (int i = i0; i < i1; ++i) {
        pbs.push_back(pull_back(g.position_mm(i, j, k), f));
        const Eigen::Vector3d e = sampler_.half_extent(pbs.back().M);
        region.extend(pbs.back().x_mm - e);
        region.extend(pbs.back().x_mm + e);
      }
  sampler_.select(region, cand);
  size_t q = 0;
  for (int k = k0; k < k1; ++k)
    for (int j = j0; j < j1; ++j)
      for (int i = i0; i < i1; ++i, ++q) fill_voxel(g.index(i, j, k), pbs[q], cand, scratch);
}

const VoxelPhysics& GradnlWarp::at(const PoseFrame& f) {
  const phantoms::Grid3& g = apparent_.grid;
  apparent_.df_ref_hz = base_.df_ref_hz();  // the scanner's centre frequency, set once per scan
  const int total = ((g.n[0] + kBlock - 1) / kBlock) * ((g.n[1] + kBlock - 1) / kBlock) *
                    ((g.n[2] + kBlock - 1) / kBlock);
  std::atomic<int> next{0};  // blocks differ in cost; each voxel is computed by one thread only
  parallel_slices(threads_, threads_, [&](int, int, int) {
    std::vector<int> cand, scratch;
    for (int b = next++; b < total; b = next++) run_block(b, f, cand, scratch);
  });
  apparent_.active.clear();
  for (size_t v = 0; v < apparent_.m0.size(); ++v)
    if (apparent_.m0[v] != 0.0f) apparent_.active.push_back(std::uint32_t(v));
  return *view_;
}

}  // namespace pmc::seqsim::detail
