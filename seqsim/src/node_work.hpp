#pragma once
// The per-node work of the production path (engine.cpp): fill a chunk's weighted bases at the
// node's pose, mark the grid rows its lines read, and gather those lines at their exact
// object-frame k.
#include <algorithm>
#include <array>
#include <cmath>
#include <complex>
#include <cstdint>
#include <vector>

#include "pmc/seqsim/fine_object.hpp"
#include "pmc/seqsim/nufft.hpp"
#include "pruned_fft.hpp"
#include "time_nodes.hpp"

namespace pmc::seqsim::detail {

struct Segments {
  std::vector<double> t_s;  // segment times since excitation
  double first = 0, step = 1;
  // Linear interpolation in time: segment index s and weight of s+1.
  void locate(double t, int& s, float& frac) const {
    if (t_s.size() == 1) {
      s = 0;
      frac = 0;
      return;
    }
    const double pos = (t - first) / step;
    s = std::clamp(int(std::floor(pos)), 0, int(t_s.size()) - 2);
    frac = float(pos - s);
  }
};

Segments make_segments(const Protocol& p, int count);

// Channels [c0, c0+nc) × readout segments [s0, s0+ns) of the scan's S, interleaved as
// slot[(s − s0)·stride + c − c0] (stride: the layout's coils per chunk).
struct Chunk {
  int c0, nc, stride;
  int s0 = 0, ns = 1;
  bool all_segments(int S) const { return s0 == 0 && ns == S; }
};

// The chunks of a layout in the order they are processed: per coil group, its segment groups in
// time order.
std::vector<Chunk> chunks_of(const ChunkLayout& lay, int channels, int segments);

// The node's voxel weights, computed once for all its chunks (the pose-dependent physics — B1,
// slab, B0, decay, coil lookup — is the costly part of a fill, and a chunk needs only its coils'
// share): per active voxel its segment phasors (amplitude · decay · off-resonance phase ·
// deapodisation, as complex<float>) and every channel's coil value.
struct NodeWeights {
  int segments = 0, channels = 0;
  size_t voxels = 0;
  std::vector<std::complex<float>> phasor;  // [voxel][segment]
  std::vector<std::complex<float>>
      coil;  // [voxel][channel]: a voxel's channels in one or two cache lines
};
// history: the spin history's factor per active voxel of physics' object (spin_history.hpp), or
// null (1).
void node_weights(const Nufft3& nufft, const VoxelPhysics& physics, const PoseFrame& f,
                  int channels, const Segments& seg, int threads, NodeWeights& out,
                  const float* history = nullptr);
// The factor each sample of a line carries besides its kernel sum: the node share, the voxel
// volume, the raster's voxel filter divided out (voxel_filter at the sample's u) and the phase
// e^{−i2π(k_S·shift + k_O·centre)}. Along the line u and the phase are linear in the sample index,
// so the filter's sines and the phasor advance by one complex rotation per sample (double; drift
// ≈ 1e-13 over a readout) instead of seven trigonometric calls per sample. Shared by the 3D gather
// and the separable path (the same arithmetic).
class LineFactor {
 public:
  LineFactor(double weight_volume, int supersample, const Eigen::Vector3d& u0,
             const Eigen::Vector3d& du, double phase0, double phase_step)
      : scale_(weight_volume),
        ss_(supersample),
        phase_(std::polar(1.0, phase0)),
        phase_step_(std::polar(1.0, phase_step)) {
    for (int a = 0; a < 3; ++a)
      for (int d = 0; d < 2; ++d) {
        const double f = M_PI / (d == 0 ? 1.0 : double(ss_));
        box_at_[a][d] = std::polar(1.0, f * u0[a]);
        box_step_[a][d] = std::polar(1.0, f * du[a]);
      }
  }
  // At the current sample, whose u is given (the filter is 1 on an axis where π·u ≤ 1e-6).
  std::complex<double> at(const double u[3]) const {
    double box = 1;
    for (int a = 0; a < 3; ++a)
      if (std::abs(M_PI * u[a]) > 1e-6) box *= box_at_[a][0].imag() / (ss_ * box_at_[a][1].imag());
    return (scale_ / box) * phase_;
  }
  void advance() {
    for (int a = 0; a < 3; ++a)
      for (int d = 0; d < 2; ++d) box_at_[a][d] *= box_step_[a][d];
    phase_ *= phase_step_;
  }

 private:
  double scale_;
  int ss_;
  std::complex<double> box_at_[3][2], box_step_[3][2], phase_, phase_step_;
};

// Fine voxel → its index in obj.active, or −1 (for NodeSource and the separable path).
void dense_index(const FineObject& obj, std::vector<std::int32_t>& dense);

// A plan and the k-space its lines are gathered into.
struct Target {
  const ScanPlan* plan;
  KSpace* ks;
};

// A line's k (cycles/mm) at sample 0 and its step per sample: in the scanner frame k_S = G·k_L, in
// the object frame k_O = Aᵀ·k_S (A: scanner_from_object, PoseFrame::A).
struct LineK {
  Eigen::Vector3d ks0, dks, ko0, dko;
};
inline LineK line_k(const Protocol& p, const LinePlan& l, const Eigen::Matrix3d& A) {
  const Eigen::Vector3d kl0 = p.k_logical(l.phase, l.partition, 0);
  LineK k;
  k.ks0 = l.G * kl0;
  k.dks = l.G * (p.k_logical(l.phase, l.partition, 1) - kl0);
  k.ko0 = A.transpose() * k.ks0;
  k.dko = A.transpose() * k.dks;
  return k;
}
// The per-sample combiner of every path (the 3D gather and the separable path): a line's factor
// from its k, its pose frame and the fine grid (share × voxel volume, voxel filter, rigid-motion
// phase less the FOV shift's), the sample's value blended in time between the readout segments
// around it, and the accumulation into the line's output. One definition, so that the paths cannot
// drift apart.
inline LineFactor line_factor(const LineK& k, const PoseFrame& f, const FineObject& obj,
                              double weight) {
  const Eigen::Vector3d h = obj.grid.spacing_mm, centre = obj.grid.centre_voxel_mm();
  return LineFactor(weight * h.prod(), obj.supersample, k.ko0.cwiseProduct(h),
                    k.dko.cwiseProduct(h),
                    -2 * M_PI * (k.ks0.dot(f.shift_mm - f.fov_shift_mm) + k.ko0.dot(centre)),
                    -2 * M_PI * (k.dks.dot(f.shift_mm - f.fov_shift_mm) + k.dko.dot(centre)));
}
// v0 at the sample's segment s, v1 at s + 1 (span 2: time-segmented; span 1: v1 unused).
inline std::complex<float> blend_segments(std::complex<float> v0, std::complex<float> v1,
                                          float frac, int span) {
  return span == 2 ? (1.0f - frac) * v0 + frac * v1 : v0;
}
inline void accumulate_sample(std::complex<float>& dst, const std::complex<double>& factor,
                              std::complex<float> v) {
  dst += std::complex<float>(factor * std::complex<double>(v));
}

// The chunk's bases from the node's weights, straight into the first FFT pass's buffers: slot
// (s − s0)·stride + c of a voxel = coil_c · phasor_s, the chunk's unused slots zero: the values a
// clear of the grid's fine part and a scatter into it would put there, so the same bits, without
// the clear and the scatter.
class NodeSource final : public FirstPassSource {
 public:
  // n, m: the fine and oversampled sizes; bases: interleaved per point (a chunk's stride ×
  // segments).
  NodeSource(const NodeWeights& w, const Chunk& ch, const std::vector<std::int32_t>& dense,
             const std::array<int, 3>& n, const std::array<int, 3>& m, int bases);
  bool fill(int axis, int other, size_t first, size_t count, std::complex<float>* buf,
            size_t len) const override;
  // The same with fine indices: the columns at offsets [first, first + count) of fine x·bases +
  // basis, in the plane at fine z (axis 1) or the row at fine y (axis 2) `fixed` (the separable
  // path).
  bool fill_fine(int axis, int fixed, size_t first, size_t count, std::complex<float>* buf,
                 size_t len) const;

 private:
  bool columns(int axis, int fixed, size_t first, size_t count, bool oversampled_x,
               std::complex<float>* buf, size_t len) const;
  const NodeWeights& w_;
  const Chunk& ch_;
  const std::vector<std::int32_t>& dense_;
  std::array<int, 3> n_, m_;
  int bases_;
};
// A readout exactly along the object's x axis (k_O's y and z fixed over the line: a still object
// at the identity pose under unrotated gradients): gather_lines then contracts its (y, z) taps once
// per line (Nufft3::contract_yz), ≈ 3× cheaper than the per-sample gather.
inline bool along_x(const Eigen::Vector3d& dk_object) {
  return dk_object.y() == 0 && dk_object.z() == 0;
}
bool readout_along_x(const Protocol& p, const LinePlan& l);
// The (y, z) rows of the oversampled grid that gathering these lines reads (Nufft3::mark_rows).
std::vector<std::uint8_t> rows_read(const Nufft3& nufft, const ScanPlan& plan,
                                    const VoxelPhysics& physics,
                                    const std::vector<LineWeight>& lines);
// Adds the lines' samples to `out` for the chunk's channels. A sample between segments s and s+1
// needs both: when a chunk holds only part of the segments, one between its last segment and the
// next chunk's first is interpolated in two halves — this chunk's value is kept in `carry`
// ([line][sample] [channel], stride per sample, for these n_lines) and the next chunk combines it
// with its own exactly as a whole chunk would, so the result does not depend on the layout. carry:
// null for whole chunks.
void gather_lines(const Nufft3& nufft, const ScanPlan& plan, const VoxelPhysics& physics,
                  const LineWeight* lines, int n_lines, const Chunk& ch, const Segments& seg,
                  int threads, KSpace& out, std::complex<float>* carry);

}  // namespace pmc::seqsim::detail
