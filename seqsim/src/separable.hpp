#pragma once
// The production path for scans whose every readout runs along the object's x axis: k_O of a line
// has fixed (y, z) components and only k_O,x varies along it. That is every line of a scan corrected
// with the true pose (G = A(t)·A(t₀)ᵀ, so k_O = A(t₀)ᵀ·k_L: the logical grid, at an identity first
// pose) and of a still scan at the identity pose without correction.
//
// The type-2 NUFFT is separable: the 3D FFT is three 1D passes and the W³ kernel taps are W per
// axis. When the targets lie on a tensor product — one set of u_y values, per u_y a set of u_z
// values, per (u_y, u_z) a line along x — each axis's W taps can be applied right after that
// axis's FFT instead of after all three:
//   y: per fine (x, z) column of every basis, the bases' values filled straight into the pass buffer
//      from the node's weights, FFT along y (oversampled My), W taps at each u_y the node's lines
//      have → T1[u_y][z][x][basis];
//   z: per (u_y, x) column, FFT along z (Mz), W taps at each u_z of that u_y → T2[(u_y, u_z)][x][basis];
//   x: per line, FFT along x (Mx) of every basis, W taps at each sample → its value per basis.
// Same kernel, deapodisation and oversampled lengths as Nufft3, so the result equals the 3D path's
// gather to float rounding; but nothing of the 2σ³-times larger oversampled grid is ever stored,
// the z and x passes run only for the (u_y, u_z) the lines have, a sample costs W taps instead of
// W³, and every basis of a node is done in one group (no coil chunks).
//
// Bases are grouped as whole coils × all segments (so a sample's two segments are in one group),
// as many coils as the memory budget holds for T1 and T2; every transform is planned for a fixed
// count of contiguous columns (or one basis), so the k-space does not depend on the grouping.
#include <complex>
#include <cstdint>
#include <vector>

#include "node_work.hpp"

namespace pmc::seqsim::detail {

// True when every line of every plan reads k_O along the object's x axis in the frame `physics`
// discretises in (|dk_O,y|, |dk_O,z| ≤ 1e-10·|dk_O| per sample: rounding of G = A·A₀ᵀ is ~1e-16).
bool lines_along_object_x(const std::vector<const ScanPlan*>& plans);

// One node of the separable path, for every target: adds each line's samples, weighted by its node
// share, into the target's k-space. `nufft` provides the sizes, kernel and deapodisation (its grid
// is never touched: constructed without one). block_done(last_line_done_index) is called after each
// block of `block` lines of the last group, in time order; it returns false to stop (cancel).
struct SeparableTarget {
  const ScanPlan* plan;
  KSpace* ks;
};
struct SeparableTimes {
  double fill_wall = 0, fill_cpu = 0, fft_wall = 0, fft_cpu = 0, gather_wall = 0, gather_cpu = 0;
};
class SeparableNode {
 public:
  SeparableNode(const Nufft3& nufft, int channels, const Segments& seg, double memory_gib, int threads);
  ~SeparableNode();
  SeparableNode(const SeparableNode&) = delete;
  SeparableNode& operator=(const SeparableNode&) = delete;

  // Coils per group for a node whose lines have n_y distinct u_y and n_pairs distinct (u_y, u_z).
  int coils_per_group(size_t n_y, size_t n_pairs) const;
  const SeparableTimes& times() const;  // y and z passes (fft), x pass and samples (gather), summed
  template <class BlockDone>
  bool run(const std::vector<SeparableTarget>& targets, const VoxelPhysics& physics, const NodeWeights& w,
           const std::vector<LineWeight>& lines, size_t block, const BlockDone& block_done);

 private:
  struct Impl;
  Impl* impl_;
  bool run_impl(const std::vector<SeparableTarget>& targets, const VoxelPhysics& physics, const NodeWeights& w,
                const std::vector<LineWeight>& lines, size_t block, bool (*done)(void*, int), void* ctx);
};

template <class BlockDone>
bool SeparableNode::run(const std::vector<SeparableTarget>& targets, const VoxelPhysics& physics,
                        const NodeWeights& w, const std::vector<LineWeight>& lines, size_t block,
                        const BlockDone& block_done) {
  auto call = [](void* ctx, int line) { return (*static_cast<const BlockDone*>(ctx))(line); };
  return run_impl(targets, physics, w, lines, block, call, const_cast<void*>(static_cast<const void*>(&block_done)));
}

}  // namespace pmc::seqsim::detail
