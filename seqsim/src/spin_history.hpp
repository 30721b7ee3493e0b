#pragma once
// Spin history (docs/engine.md, "Spin history"): per active fine voxel and per tissue inside it,
// the longitudinal magnetisation Mz before each excitation, in double precision, in units of the
// tissue's M0. Ideal spoiling: the transverse magnetisation is gone before the next excitation.
// Excitation n flips by α_n = α·flip_scale (B1⁺ at the voxel's scanner position × the slab profile
// averaged over its extent along that TR's slab normal; VoxelPhysics::flip_scale), the signal is
// ∝ Mz_n·sin α_n, and
//   Mz_{n+1} = 1 + (Mz_n·cos α_n − 1)·E1,   E1 = e^{−TR/T1}.
// At a fixed flip the recursion has the closed form Mz_{n+k} = Mss + (Mz_n − Mss)·(E1·cos α)^k,
// Mss = (1 − E1)/(1 − E1·cos α), which the engine uses over every stretch of lines that share
// their flips.
//
// The engine reads the history only at its time nodes: the factor a node's weights carry is
//   H = Σ_t share_t · Mz_t·sin α / (Mss_t(α₀)·sin α₀)
// (1 in the steady state of the nominal flip α₀; the painted m0 already holds PD·Ernst(α₀)·E2*).
#include <array>
#include <cstdint>
#include <vector>

#include "pmc/seqsim/fine_object.hpp"

namespace pmc::seqsim::detail {

// A frame's flips, per tracked voxel.
struct Flips {
  std::vector<double> c, s;   // cos α, sin α
  std::vector<double> log_c;  // ln cos α (NaN where cos α ≤ 0)
};

class SpinHistory {
 public:
  // physics' object must hold the tissue shares (FineObject::history_tissues, build_fine_object
  // with spinhistory). stride > 1: only every stride-th active voxel is tracked (node placement's
  // estimate of the deviation; factors() then needs stride 1).
  SpinHistory(const VoxelPhysics& physics, const phantoms::Phantom& phantom, const Protocol& p,
              int threads, int stride = 1);
  // The flips of every active voxel at a frame.
  void flips(const PoseFrame& f, Flips& out) const;
  // The state before the first acquired line, at its flips: the steady state (start = steady), or
  // fully relaxed followed by `dummy` excitations (start = relaxed).
  void start(const Flips& f, SpinStart start, int dummy);
  // n excitations at fixed flips (closed form).
  void hold(const Flips& f, long n);
  // One excitation with cos α = (1 − λ)·a.c + λ·b.c (the flip a line between two nodes takes).
  void step(const Flips& a, const Flips& b, double lambda);
  // One excitation per λ in turn, cos α = a.c + λ·(b.c − a.c): blocks of voxels kept in cache
  // while every λ is applied.
  void steps(const Flips& a, const Flips& b, const std::vector<double>& lambdas);
  // The factor H of every active voxel at the current state (its next excitation at flips f).
  void factors(const Flips& f, std::vector<float>& out) const;
  // The factor of the steady state of flips f (every compartment at Mss(α), whatever the state):
  // the weight sets' part of H when the deviation H − H_steady has time nodes of its own
  // (docs/engine.md, "Spin history with node reuse").
  void steady_factors(const Flips& f, std::vector<float>& out) const;
  // H − H_steady of every tracked voxel at the flip a line between two nodes takes (cos α =
  // (1 − λ)·a.c + λ·b.c, sin α ≥ 0 from it), into out[0, voxels()).
  void deviation_at(const Flips& a, const Flips& b, double lambda, float* out) const;
  // For history-node placement (time_nodes.hpp): the largest |H − H_steady| over the voxels, with
  // the slowest and fastest decay per TR, r = E1·cos α, among the voxels whose deviation is above
  // `floor`.
  struct Deviation {
    double max = 0;
    double r_slow = 0, r_fast = 1;
  };
  Deviation deviation(const Flips& f, double floor) const;

  size_t voxels() const { return share_.size(); }
  // Mz of compartment k (0: the voxel's first tissue, 1: its second) of tracked voxel a (stride
  // 1: active voxel a).
  double mz(size_t a, int k) const { return mz_[size_t(k)][a]; }

 private:
  const VoxelPhysics& physics_;
  int threads_;
  double flip_rad_;
  std::vector<double> e1_, log_e1_, ernst_nominal_;   // per tissue
  std::vector<std::uint32_t> voxel_;                  // tracked voxels' fine indices
  std::vector<std::array<std::uint16_t, 2>> tissue_;  // per active voxel
  std::vector<float> share_;                          // of the first tissue
  std::array<std::vector<double>, 2> mz_;
  // Σ_t share_t·m_t / (Mss_t(α₀)·sin α₀) over tracked voxel a's two compartments (m1 unread when
  // the first holds all of it), without the sin α of the flip.
  double share_weighted(size_t a, double m0, double m1) const;
};

}  // namespace pmc::seqsim::detail

#include "time_nodes.hpp"

namespace pmc::seqsim::detail {

// The largest miss of the chord of r^m over m ∈ [0, Δ] (linear interpolation in time of a decay
// by r per TR between two nodes Δ TRs apart), per unit of the deviation at the first node.
double chord_miss(double r, long delta);

// The pose nodes with the nodes the spin history needs (docs/engine.md, "Spin history"): in the
// stretches held at a node's frame (lines of share 0 after node i, of share 1 before node i+1, or
// the whole of a one-node scan) nodes at that frame, placed so that linear interpolation in time
// of every voxel's factor misses it by at most `tolerance` (of the voxel's nominal steady-state
// signal), from the history's deviation and its slowest and fastest decay at the stretch's
// start. Runs the history through the scan (h is left at the end; the engine starts it again).
// max_deviation: the largest |H − H_steady| at any node of the result (0 when the history never
// leaves the steady state of the flips it meets).
TimeNodes add_history_nodes(const ScanPlan& plan, const TimeNodes& pose_nodes, SpinHistory& h,
                            const VoxelPhysics& physics, double tolerance,
                            double* max_deviation = nullptr);

// Spin history with node reuse (docs/engine.md, "Spin history with node reuse"): the weight sets
// of `pose` (reused poses) carry the steady-state factor of their flips, and the history's
// deviation from it, H − H_steady, gets nodes of its own in time order, each at its own line's
// pose, the lines between two of them sharing them by time. Placed greedily on the tracked voxels
// of h (a sample of the object: every line's deviation is kept, lines × voxels floats) so that the
// deviation interpolated linearly in time misses every line's by at most `tolerance` on each
// tracked voxel; none when the deviation never exceeds the tolerance. Every line's flip is its
// share between its pose segment's nodes, as the engine's pass takes it (excite_lines). Runs the
// history through the scan (h is left at the end).
TimeNodes deviation_nodes(const ScanPlan& plan, const TimeNodes& pose, SpinHistory& h,
                          const VoxelPhysics& physics, double tolerance,
                          double* max_deviation = nullptr);

// The flips at the frames of pose nodes, two at a time (a segment's ends), on h's tracked voxels.
class FlipCache {
 public:
  FlipCache(const ScanPlan& plan, const TimeNodes& pose, const VoxelPhysics& physics,
            const SpinHistory& h)
      : plan_(plan), pose_(pose), physics_(physics), h_(h) {}
  // The flips at node i's frame; `keep`, if given, stays cached (the other end of a segment).
  const Flips& at(size_t i, const Flips* keep = nullptr);

 private:
  const ScanPlan& plan_;
  const TimeNodes& pose_;
  const VoxelPhysics& physics_;
  const SpinHistory& h_;
  std::array<Flips, 2> f_{};
  std::array<int, 2> line_{-1, -1};
};

// The excitations of lines [from, to) along the pose nodes, each at its share between its
// segment's nodes' flips.
void excite_lines(const TimeNodes& pose, int from, int to, FlipCache& flips, SpinHistory& h);
// H − H_steady of every tracked voxel at line l's flip (its share between its segment's nodes'
// flips, as excite_lines takes it), the state before line l's excitation.
void line_deviation(const TimeNodes& pose, int l, FlipCache& flips, const SpinHistory& h,
                    std::vector<float>& out);

// The excitations of the lines from node i's line up to node i+1's (exclusive), each at the flip
// of its share between the two nodes' frames: fa, fb the flips at node i's and node i+1's frames.
void advance_history(const ScanPlan& plan, const TimeNodes& nodes, size_t i, const Flips& fa,
                     const Flips& fb, SpinHistory& h);

// gradnl: the factor of each active voxel of the apparent object (node's physics) from the voxel of
// the true object its signal comes from (its position plus FineObject::origin_offset_mm; nearest
// fine voxel; 1 where that voxel is not active).
void map_history(const FineObject& truth, const std::vector<std::int32_t>& dense_truth,
                 const FineObject& apparent, const std::vector<float>& factors,
                 std::vector<float>& out);

// The frame of node i's weights (its frame line's pose and G).
PoseFrame node_frame(const ScanPlan& plan, const TimeNodes& nodes, size_t i,
                     const VoxelPhysics& physics);

}  // namespace pmc::seqsim::detail
