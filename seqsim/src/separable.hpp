#pragma once
// The production path for scans whose every readout runs along the object's x axis: k_O of a line
// has fixed (y, z) components and only k_O,x varies along it. That is every line of a scan
// corrected with the true pose (G = A(t)·A(t₀)ᵀ, so k_O = A(t₀)ᵀ·k_L: the logical grid, at an
// identity first pose) and of a still scan at the identity pose without correction.
//
// The type-2 NUFFT is separable: the 3D FFT is three 1D passes and the W³ kernel taps are W per
// axis. When the targets lie on a tensor product — one set of u_y values, per u_y a set of u_z
// values, per (u_y, u_z) a line along x — each axis's W taps can be applied right after that
// axis's FFT instead of after all three:
//   y: per fine (x, z) column of every basis, the bases' values filled straight into the pass
//   buffer
//      from the node's weights, FFT along y (oversampled My), W taps at each u_y the node's lines
//      have → T1[u_y][z][x][basis];
//   z: per (u_y, x) column, FFT along z (Mz), W taps at each u_z of that u_y → T2[(u_y,
//   u_z)][x][basis]; x: per line, FFT along x (Mx) of every basis, W taps at each sample → its
//   value per basis.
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
#include <functional>
#include <memory>
#include <vector>

#include "node_work.hpp"

namespace pmc::seqsim::detail {

// True when every line of every plan reads k_O along the object's x axis in the plans' frame
// (|dk_O,y|, |dk_O,z| ≤ 1e-10·|dk_O| per sample: rounding of G = A·A₀ᵀ is ~1e-16).
bool lines_along_object_x(const std::vector<const ScanPlan*>& plans);

// One node of the separable path, for every target: adds each line's samples, weighted by its node
// share, into the target's k-space. `nufft` provides the sizes, kernel and deapodisation (its grid
// is never touched: constructed without one). The y and z passes count as the fft stage, the x
// passes and samples as the gather stage of `st`. block_done(last line index done) is called after
// each block of `block` lines of the last group, in time order; it returns false to stop (cancel).
class SeparableNode {
 public:
  SeparableNode(const Nufft3& nufft, int channels, const Segments& seg, double memory_gib,
                int threads);
  ~SeparableNode();
  SeparableNode(const SeparableNode&) = delete;
  SeparableNode& operator=(const SeparableNode&) = delete;

  // dense: dense_index of physics.object(), the object w was computed for.
  bool run(const std::vector<Target>& targets, const VoxelPhysics& physics, const NodeWeights& w,
           const std::vector<std::int32_t>& dense, const std::vector<LineWeight>& lines,
           size_t block, EngineStats& st, const std::function<bool(int)>& block_done);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace pmc::seqsim::detail
