#pragma once
// 3D RF-spoiled gradient echo protocol and its k-space sampling (docs/CONVENTIONS.md):
//   readout sample n = 0..Nro-1 (Nro = oversampling·Nx) at k_read = (n −
//   Nro/2)/(oversampling·FOVx), phase line j at (j − Ny/2)/FOVy, partition p at (p − Nz/2)/FOVz,
//   all in cycles/mm (logical frame L). Sample time since the line's excitation: TE + (n −
//   Nro/2)·dwell, dwell = 1/(BW_per_pixel·Nro).
#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

namespace pmc::seqsim {

enum class LineOrder { kPhaseOuter, kPartitionOuter };  // phase outer: ℓ = j·Nz + p

// The magnetisation before the first acquired line. steady: every voxel at its steady state for
// the first line's pose. relaxed: fully relaxed (M0), then `dummy_trs` dummy excitations at the
// first line's pose.
enum class SpinStart { steady, relaxed };

inline constexpr int kMaxDummyTrs = 100000;

struct Protocol {
  std::string name = "quick";
  std::array<int, 3> matrix{80, 64, 16};  // reconstructed read × phase × partition
  Eigen::Vector3d voxel_mm{2.0, 2.5, 8.0};
  int readout_oversampling = 2;
  double tr_ms = 7.5;
  double te_ms = 3.76;
  double flip_deg = 8;
  double bandwidth_hz_per_pixel = 400;
  LineOrder line_order = LineOrder::kPhaseOuter;
  double slab_mm = 128;  // slab along scanner z, centred at the isocentre
  // 0: ideal slab profile. > 0: the flip rises linearly from 0 to full over this width, centred on
  // each nominal edge ±slab_mm/2; < slab_mm.
  double slab_edge_mm = 0;
  SpinStart start = SpinStart::steady;
  int dummy_trs = 0;  // 0..kMaxDummyTrs; dummy excitations before line 0 (start = relaxed)

  Eigen::Vector3d fov_mm() const {
    return voxel_mm.cwiseProduct(Eigen::Vector3d(matrix[0], matrix[1], matrix[2]));
  }
  int n_readout() const { return readout_oversampling * matrix[0]; }
  // The readout's centre sample, Nro/2 (k_read = 0; ISMRMRD's center_sample).
  int centre_sample() const { return n_readout() / 2; }
  int n_lines() const { return matrix[1] * matrix[2]; }
  double readout_s() const { return 1.0 / bandwidth_hz_per_pixel; }
  double dwell_s() const { return readout_s() / n_readout(); }
  double scan_duration_s() const { return n_lines() * tr_ms * 1e-3; }
  // Encoding indices of TR ℓ.
  void line_indices(int tr, int& phase, int& partition) const;
  int tr_of(int phase, int partition) const;
  // Logical-frame k (cycles/mm) of sample n of a line.
  Eigen::Vector3d k_logical(int phase, int partition, double n) const;
  // Time of sample n since the line's excitation (s).
  double sample_time_s(double n) const { return te_ms * 1e-3 + (n - centre_sample()) * dwell_s(); }

  // Throws pmc::Error naming `where` (a file name or "preset NAME"), the key, value and the rule.
  void validate(const std::string& where) const;
};

// "fig9", "fig8", "quick" (docs/protocols.md). Throws pmc::Error for another name.
Protocol preset_protocol(const std::string& name);
std::vector<std::string> preset_names();
// TOML file: optional `preset = "NAME"` as the base, then any field (see docs/protocols.md).
Protocol load_protocol_toml(const std::string& path);
// A preset name or a .toml path.
Protocol resolve_protocol(const std::string& preset_or_file);

std::string to_string(LineOrder order);
std::string to_string(SpinStart start);  // "steady", "relaxed"

}  // namespace pmc::seqsim
