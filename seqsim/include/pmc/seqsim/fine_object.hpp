#pragma once
// The object as the engine sees it: maps on a fine OBJECT-frame grid, and the per-voxel physics
// (effect weights at a pose and time). Public so tests can build a direct-summation reference on
// exactly the same object.
#include <Eigen/Core>
#include <array>
#include <cmath>
#include <complex>
#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include "pmc/phantoms/grid.hpp"
#include "pmc/seqsim/engine.hpp"

namespace pmc::seqsim {
namespace detail {
class CoilMaps;
struct VoxelSite;  // effect_units.hpp
}  // namespace detail

struct FineObject {
  phantoms::Grid3 grid;              // object frame, Grid3::centred
  std::vector<float> m0;             // PD·Ernst·E2*(TE) at nominal flip, partial volume
  std::vector<std::uint16_t> label;  // centre-sample tissue label
  std::array<std::vector<float>, 6> dipole_ppm;  // xx, yy, zz, xy, xz, yz; empty without b0
  std::vector<std::uint32_t> active;             // voxels with m0 ≠ 0
  double df_ref_hz = 0;  // centre frequency: mean object field at the reference pose
  // gradnl (gradnl_warp.hpp): the signal encoded at voxel v comes from x_O(v) + origin_offset_mm[v]
  // (its true position, where coils, B1, slab and shim act); empty = every offset zero.
  std::vector<Eigen::Vector3f> origin_offset_mm;
  int supersample = 1;  // raster sub-samples per axis (sets the voxel filter)
  // spinhistory (spin_history.hpp): per active voxel (index into `active`) the two tissues that
  // hold most of its m0 and the first one's share of it (1 for a voxel of one tissue; a third
  // tissue's share goes to the second). Empty without spinhistory.
  std::vector<std::array<std::uint16_t, 2>> history_tissues;
  std::vector<float> history_share;
};

// Transfer function of the raster's voxel average at u = k·h (cycles per voxel) per axis: the mean
// of `ss` equispaced sub-samples, Π sin(πu)/(ss·sin(πu/ss)) — the box filter Π sinc(u) as ss → ∞.
// Dividing it out makes the grid's DTFT approximate the continuous phantom's transform.
inline double voxel_filter(const double u[3], int ss) {
  double f = 1;
  for (int a = 0; a < 3; ++a) {
    const double x = M_PI * u[a];
    if (std::abs(x) > 1e-9) f *= std::sin(x) / (ss * std::sin(x / ss));
  }
  return f;
}

// Fine grid: spacing from the object-frame k extent the plan samples, extent from the phantom
// bounds.
phantoms::Grid3 choose_fine_grid(const ScanPlan& plan, const phantoms::Phantom& phantom,
                                 const EngineOptions& o);
FineObject build_fine_object(const ScanPlan& plan, const phantoms::Phantom& phantom,
                             const EngineOptions& o, const phantoms::Grid3& grid);
// Six dipole-kernel maps D_ij (ppm of B0 per unit susceptibility ppm), padded FFT with air around.
std::array<std::vector<float>, 6> dipole_maps(const phantoms::Phantom& phantom,
                                              const phantoms::Grid3& grid, int threads = 2);
// The susceptibility field at voxel v for B0 along the unit object-frame direction b: ppm of B0,
// Σ_ij b_i b_j D_ij over the six maps (the off-diagonal ones count twice). Times the scanner's
// larmor_hz_per_ppm it is the engine's field in Hz, before the centre frequency is taken out.
inline double dipole_field_ppm(const std::array<std::vector<float>, 6>& D, size_t v,
                               const Eigen::Vector3d& b) {
  return b.x() * b.x() * double(D[0][v]) + b.y() * b.y() * double(D[1][v]) +
         b.z() * b.z() * double(D[2][v]) +
         2 * (b.x() * b.y() * double(D[3][v]) + b.x() * b.z() * double(D[4][v]) +
              b.y() * b.z() * double(D[5][v]));
}

struct PoseFrame {
  Eigen::Matrix3d A = Eigen::Matrix3d::Identity();     // scanner_from_object
  Eigen::Vector3d shift_mm = Eigen::Vector3d::Zero();  // x_S = A·x_O + shift = A(x_O − c) + c + d
  Eigen::Vector3d b_object{0, 0, 1};  // B0 direction in the object frame, Aᵀ·b̂0
  // The slab-select direction: the logical z axis under the applied gradient rotation, n_S = G·ẑ
  // (the sequence rotates its whole logical frame, slab select included; CONVENTIONS.md), and the
  // same in the object frame, Aᵀ·n_S.
  Eigen::Vector3d slab_normal_scanner{0, 0, 1}, slab_normal_object{0, 0, 1};
  // The line's FOV shift Δ (LinePlan::fov_shift_mm): the receive phase is e^{−i2π k_S·(x_S − Δ)}
  // and the slab is centred at n_S·Δ along its normal (slab_offset_mm).
  Eigen::Vector3d fov_shift_mm = Eigen::Vector3d::Zero();
  double slab_offset_mm = 0;
};

// The slab profile averaged over an interval [z − half, z + half] (mm along the slab normal, the
// slab centred at 0): the ideal profile (edge 0: 1 inside |z| < slab/2, 0 outside) or a linear
// transition of width `edge` centred on each nominal edge. half = 0: the profile at z.
double slab_fraction(double z, double half, double slab_mm, double edge_mm);

struct VoxelTerms {
  float amp = 0;          // real: m0 · B1 factor · slab fraction (spin history: m0 alone)
  float df_hz = 0;        // off-resonance
  float decay_per_s = 0;  // 1/T2* along the readout (0 without t2star)
  std::vector<std::complex<float>> coil;
  Eigen::Vector3d gradnl_mm = Eigen::Vector3d::Zero();  // encoding displacement, scanner frame
};

// The receive-field table VoxelPhysics tabulates for an object on `grid` (null without coils or for
// coil_table_mm = 0: fields exact per voxel). Throws pmc::Error for more channels than coil
// elements.
std::shared_ptr<const detail::CoilMaps> make_coil_table(const phantoms::Grid3& grid,
                                                        const phantoms::ScannerGeometry& scanner,
                                                        const Effects& effects, int n_channels,
                                                        const Eigen::Vector3d& centre_mm,
                                                        double coil_table_mm, int threads);

namespace detail {
// The per-scan tables the effect units read (seqsim/src/effect_units.hpp).
struct VoxelTables {
  const phantoms::ScannerGeometry* scanner = nullptr;
  double te_s = 0, flip_rad = 0, slab_mm = 0, slab_edge_mm = 0;
  std::vector<double> e1, r2s, ernst_nominal;  // per tissue: E1, 1/T2* (s⁻¹), Ernst(α, E1)
  std::shared_ptr<const CoilMaps> coil_maps;   // null: fields exact per voxel
};
}  // namespace detail

// The voxel's factors at a frame: each effect of `effects` is one unit (effect_units.hpp) that
// gives its factor through one interface; this class runs the active units' hooks.
class VoxelPhysics {
 public:
  // coil_table_mm > 0: receive fields tabulated at that spacing (production); 0: exact per voxel.
  VoxelPhysics(const FineObject& obj, const phantoms::Phantom& phantom,
               const phantoms::ScannerGeometry& scanner, const Protocol& protocol,
               const Effects& effects, int n_channels, const Eigen::Vector3d& centre_mm,
               double coil_table_mm = 0, int threads = 2);
  // With a table make_coil_table built for obj.grid, these coils and centre (e.g. an
  // ObjectCache's).
  VoxelPhysics(const FineObject& obj, const phantoms::Phantom& phantom,
               const phantoms::ScannerGeometry& scanner, const Protocol& protocol,
               const Effects& effects, int n_channels, const Eigen::Vector3d& centre_mm,
               std::shared_ptr<const detail::CoilMaps> coil_table);
  // The frame of a line: its pose, the gradient rotation G it was acquired with and its FOV shift
  // Δ (G sets the slab-select direction, Δ the slab's centre and the receive phase; the defaults
  // give a frame for pose-only quantities).
  PoseFrame frame(const phantoms::Pose& pose,
                  const Eigen::Matrix3d& G = Eigen::Matrix3d::Identity(),
                  const Eigen::Vector3d& fov_shift_mm = Eigen::Vector3d::Zero()) const;
  PoseFrame line_frame(const LinePlan& l) const { return frame(l.pose, l.G, l.fov_shift_mm); }
  // The voxel's flip relative to the nominal one at this frame: the product of the active units'
  // flip factors (B1⁺ at its scanner position with b1, the slab profile averaged over its extent
  // along the slab normal with slab).
  double flip_scale(std::uint32_t v, const PoseFrame& f) const;
  // The voxel's steady-state amplitude at this frame: m0 times the active units' steady factors
  // (the B1⁺ ratio of its label's spoiled-GRE signal, the slab fraction): the amplitude terms()
  // gives without spin history.
  double steady_amp(std::uint32_t v, const PoseFrame& f) const;
  const Effects& effects() const { return effects_; }
  int n_channels() const { return n_channels_; }
  // Terms of voxel v for channels [c0, c0+nc).
  void terms(std::uint32_t v, const PoseFrame& f, int c0, int nc, VoxelTerms& out) const;
  double te_s() const { return tables_.te_s; }
  const FineObject& object() const { return *obj_; }
  const detail::VoxelTables& tables() const { return tables_; }
  // The centre frequency b0 is relative to: object().df_ref_hz unless set here — the engine sets it
  // per scan, so that an object shared by several scans (ObjectCache) is never written to.
  double df_ref_hz() const { return df_ref_hz_ ? *df_ref_hz_ : obj_->df_ref_hz; }
  void set_df_ref_hz(double hz) { df_ref_hz_ = hz; }
  // The same physics and per-scan tables (coil table, tissue constants) on another object of the
  // same grid, e.g. a node's apparent object under gradient nonlinearity. obj must outlive the
  // copy.
  VoxelPhysics with_object(const FineObject& obj) const;

 private:
  Eigen::Vector3d position_of(std::uint32_t v) const;  // object frame (gradnl: its true origin)
  detail::VoxelSite site(std::uint32_t v, const PoseFrame& f) const;
  const FineObject* obj_;
  Effects effects_;
  int n_channels_;
  Eigen::Vector3d centre_mm_;
  detail::VoxelTables tables_;
  bool coil_set_ = false;  // an active unit writes the coil vector (else it is ones)
  std::optional<double> df_ref_hz_;
};

// Weight at time t (s since excitation): amp·coil·exp(−i2πΔf·t − (t − TE)/T2*).
inline std::complex<double> voxel_weight(const VoxelTerms& t, int c, double time_s, double te_s) {
  const double ph = -2 * M_PI * double(t.df_hz) * time_s;
  const double mag = double(t.amp) * std::exp(-(time_s - te_s) * double(t.decay_per_s));
  return std::complex<double>(t.coil[size_t(c)]) * std::polar(mag, ph);
}

// m0-weighted mean of the susceptibility field (Hz) over the object for B0 direction b_object.
double mean_object_field_hz(const FineObject& obj, const Eigen::Vector3d& b_object,
                            double larmor_hz_per_ppm);

// Direct summation over the fine grid, per line at its exact pose and per sample at its exact time
// (the test reference; cost lines·samples·voxels). Same output layout as simulate(), without noise.
// history: with spin history, the factor of every line and active voxel ([line][active index],
// the test's own recursion); null: 1.
KSpace simulate_direct(const ScanPlan& plan, const VoxelPhysics& physics, int threads = 2,
                       const std::vector<float>* history = nullptr);

}  // namespace pmc::seqsim
