#include "pmc/seqsim/fine_object.hpp"

#include <algorithm>
#include <cmath>

#include "coil_maps.hpp"
#include "parallel.hpp"
#include "pmc/core/error.hpp"

namespace pmc::seqsim {

phantoms::Grid3 choose_fine_grid(const ScanPlan& plan, const phantoms::Phantom& phantom,
                                 const EngineOptions& o) {
  const Protocol& p = plan.protocol;
  Eigen::Vector3d kmax = Eigen::Vector3d::Constant(1e-6);
  for (const LinePlan& l : plan.lines) {
    const Eigen::Matrix3d to_object =
        l.pose.q_scanner_from_object.toRotationMatrix().transpose() * l.G;
    for (double n : {0.0, double(p.n_readout() - 1)})
      kmax = kmax.cwiseMax((to_object * p.k_logical(l.phase, l.partition, n)).cwiseAbs());
  }
  const Eigen::AlignedBox3d box = phantom.bounds_mm();
  if (box.isEmpty()) throw bad_input("engine: phantom '" + phantom.name + "' has no extent");
  const Eigen::Vector3d extent = box.sizes() + Eigen::Vector3d::Constant(2 * o.accuracy.margin_mm);
  Eigen::Vector3d h;
  std::array<int, 3> n{};
  for (int a = 0; a < 3; ++a) {
    h[a] = std::min(1.0 / (o.accuracy.grid_factor * kmax[a]), o.accuracy.max_spacing_mm);
    n[size_t(a)] = std::max(2, int(std::ceil(extent[a] / h[a])) + 1);
  }
  return phantoms::Grid3::centred(n, h, box.center());
}

namespace {
// Each active voxel's two main tissues and the first one's share of its m0, from the raster's own
// sub-samples (phantoms::rasterize_shares: the same partial-volume rule and texture).
void history_shares(const phantoms::Phantom& phantom, const Protocol& p, const EngineOptions& o,
                    FineObject& obj) {
  const std::vector<phantoms::TissueShares> shares = phantoms::rasterize_shares(
      phantom, obj.grid, steady_state_values(phantom, p), o.accuracy.supersample, true);
  obj.history_tissues.resize(obj.active.size());
  obj.history_share.resize(obj.active.size());
  for (size_t a = 0; a < obj.active.size(); ++a) {
    const phantoms::TissueShares& s = shares[obj.active[a]];
    obj.history_tissues[a] = s.tissue;
    obj.history_share[a] = s.tissue[0] == s.tissue[1] ? 1.0f : s.first_share;
  }
}
}  // namespace

FineObject build_fine_object(const ScanPlan& plan, const phantoms::Phantom& phantom,
                             const EngineOptions& o, const phantoms::Grid3& grid) {
  FineObject obj;
  obj.grid = grid;
  obj.supersample = o.accuracy.supersample;
  obj.m0 = phantoms::rasterize(phantom, grid, steady_state_values(phantom, plan.protocol),
                               o.accuracy.supersample, true);
  const std::vector<int> labels = phantoms::rasterize_labels(phantom, grid);
  obj.label.resize(labels.size());
  for (size_t v = 0; v < labels.size(); ++v) obj.label[v] = std::uint16_t(labels[v]);
  for (size_t v = 0; v < obj.m0.size(); ++v)
    if (obj.m0[v] != 0.0f) obj.active.push_back(std::uint32_t(v));
  if (o.physics.effects.b0) obj.dipole_ppm = dipole_maps(phantom, grid, o.resources.threads);
  if (o.physics.effects.spinhistory) history_shares(phantom, plan.protocol, o, obj);
  return obj;
}

namespace {
void check_channels(const phantoms::ScannerGeometry& scanner, const Effects& effects,
                    int n_channels) {
  if (effects.coils && n_channels > int(scanner.coils.size()))
    throw bad_input("engine: " + std::to_string(n_channels) +
                    " channels requested but the scanner has " +
                    std::to_string(scanner.coils.size()) + " coil elements");
}
}  // namespace

std::shared_ptr<const detail::CoilMaps> make_coil_table(const phantoms::Grid3& g,
                                                        const phantoms::ScannerGeometry& scanner,
                                                        const Effects& effects, int n_channels,
                                                        const Eigen::Vector3d& centre_mm,
                                                        double coil_table_mm, int threads) {
  check_channels(scanner, effects, n_channels);
  if (!effects.coils || !(coil_table_mm > 0)) return nullptr;
  // Cover every scanner position the object can reach: its grid corners about the centre, plus
  // the centre's offset and a margin for translations.
  double reach = 0;
  for (int c = 0; c < 8; ++c)
    reach = std::max(reach, (g.position_mm((c & 1) * (g.n[0] - 1), ((c >> 1) & 1) * (g.n[1] - 1),
                                           (c >> 2) * (g.n[2] - 1)) -
                             centre_mm)
                                .norm());
  return std::make_shared<detail::CoilMaps>(scanner, n_channels, reach + centre_mm.norm() + 20,
                                            coil_table_mm, threads);
}

VoxelPhysics::VoxelPhysics(const FineObject& obj, const phantoms::Phantom& phantom,
                           const phantoms::ScannerGeometry& scanner, const Protocol& protocol,
                           const Effects& effects, int n_channels, const Eigen::Vector3d& centre_mm,
                           double coil_table_mm, int threads)
    : VoxelPhysics(obj, phantom, scanner, protocol, effects, n_channels, centre_mm,
                   make_coil_table(obj.grid, scanner, effects, n_channels, centre_mm, coil_table_mm,
                                   threads)) {}

namespace {
double ernst(double flip, double e1) {
  return std::sin(flip) * (1 - e1) / (1 - std::cos(flip) * e1);
}
}  // namespace

VoxelPhysics::VoxelPhysics(const FineObject& obj, const phantoms::Phantom& phantom,
                           const phantoms::ScannerGeometry& scanner, const Protocol& protocol,
                           const Effects& effects, int n_channels, const Eigen::Vector3d& centre_mm,
                           std::shared_ptr<const detail::CoilMaps> coil_table)
    : obj_(&obj),
      phantom_(phantom),
      scanner_(scanner),
      effects_(effects),
      n_channels_(n_channels),
      centre_mm_(centre_mm),
      te_s_(protocol.te_ms * 1e-3),
      flip_rad_(protocol.flip_deg * M_PI / 180),
      slab_mm_(protocol.slab_mm),
      slab_edge_mm_(protocol.slab_edge_mm),
      coil_maps_(std::move(coil_table)) {
  check_channels(scanner, effects, n_channels);
  for (const auto& t : phantom.tissues) {
    e1_.push_back(t.t1_ms > 0 ? std::exp(-protocol.tr_ms / t.t1_ms) : 0.0);
    ernst_nominal_.push_back(
        ernst(flip_rad_, e1_.back()));  // the B1 ratio's denominator, per tissue
    r2s_.push_back(effects.t2star && t.t2star_ms > 0 ? 1e3 / t.t2star_ms : 0.0);
  }
}

VoxelPhysics VoxelPhysics::with_object(const FineObject& obj) const {
  VoxelPhysics p(*this);
  p.obj_ = &obj;
  return p;
}

PoseFrame VoxelPhysics::frame(const phantoms::Pose& pose, const Eigen::Matrix3d& G) const {
  PoseFrame f;
  f.A = pose.q_scanner_from_object.normalized().toRotationMatrix();
  f.shift_mm = centre_mm_ - f.A * centre_mm_ + pose.d_mm;
  f.b_object = f.A.transpose() * scanner_.b0_direction();
  f.slab_normal_scanner = G.col(2);
  f.slab_normal_object = f.A.transpose() * f.slab_normal_scanner;
  return f;
}

double slab_fraction(double z, double half, double slab_mm, double edge_mm) {
  if (!(edge_mm > 0)) {
    if (!(half > 0)) return std::abs(z) < 0.5 * slab_mm ? 1.0 : 0.0;
    return std::clamp((0.5 * slab_mm - std::abs(z)) / (2 * half) + 0.5, 0.0, 1.0);
  }
  const double a = 0.5 * (slab_mm - edge_mm), b = 0.5 * (slab_mm + edge_mm);
  // The antiderivative of the symmetric trapezoid, G(u) = ∫_0^u p for u ≥ 0, odd in z.
  auto prim = [&](double zz) {
    const double u = std::abs(zz);
    const double g = u <= a   ? u
                     : u >= b ? 0.5 * slab_mm
                              : a + (u - a) - (u - a) * (u - a) / (2 * edge_mm);
    return zz < 0 ? -g : g;
  };
  if (!(half > 0)) {
    const double u = std::abs(z);
    return u <= a ? 1.0 : u >= b ? 0.0 : (b - u) / edge_mm;
  }
  return std::clamp((prim(z + half) - prim(z - half)) / (2 * half), 0.0, 1.0);
}

double VoxelPhysics::flip_scale(std::uint32_t v, const PoseFrame& f) const {
  if (!effects_.b1 && !effects_.slab) return 1.0;
  const Eigen::Vector3d x_s = f.A * position_of(v) + f.shift_mm;
  double scale = effects_.b1 ? scanner_.b1_scale(x_s) : 1.0;
  if (effects_.slab) scale *= slab_of(x_s, f);
  return scale;
}

double VoxelPhysics::steady_amp(std::uint32_t v, const Eigen::Vector3d& x_s,
                                const PoseFrame& f) const {
  const std::uint16_t lab = obj_->label[v];
  double amp = obj_->m0[v];
  if (effects_.b1 && e1_[lab] > 0)
    amp *= ernst(flip_rad_ * scanner_.b1_scale(x_s), e1_[lab]) / ernst_nominal_[lab];
  if (effects_.slab) amp *= slab_of(x_s, f);
  return amp;
}

double VoxelPhysics::steady_amp(std::uint32_t v, const PoseFrame& f) const {
  return steady_amp(v, f.A * position_of(v) + f.shift_mm, f);
}

double VoxelPhysics::slab_of(const Eigen::Vector3d& x_s, const PoseFrame& f) const {
  // The voxel's extent along the slab normal, then the profile averaged over it.
  const phantoms::Grid3& g = obj_->grid;
  const Eigen::Vector3d& n = f.slab_normal_object;
  const double half =
      0.5 * (std::abs(n.x()) * g.spacing_mm.x() + std::abs(n.y()) * g.spacing_mm.y() +
             std::abs(n.z()) * g.spacing_mm.z());
  return slab_fraction(f.slab_normal_scanner.dot(x_s), half, slab_mm_, slab_edge_mm_);
}

Eigen::Vector3d VoxelPhysics::position_of(std::uint32_t v) const {
  const FineObject& obj = *obj_;
  const phantoms::Grid3& g = obj.grid;
  const int i = int(v % std::uint32_t(g.n[0])),
            j = int((v / std::uint32_t(g.n[0])) % std::uint32_t(g.n[1])),
            k = int(v / (std::uint32_t(g.n[0]) * std::uint32_t(g.n[1])));
  Eigen::Vector3d x_o = g.position_mm(i, j, k);
  if (!obj.origin_offset_mm.empty()) x_o += obj.origin_offset_mm[v].cast<double>();
  return x_o;
}

double mean_object_field_hz(const FineObject& obj, const Eigen::Vector3d& b,
                            double larmor_hz_per_ppm) {
  if (obj.dipole_ppm[0].empty()) return 0;
  double sw = 0, s = 0;
  const auto& D = obj.dipole_ppm;
  for (std::uint32_t v : obj.active) {
    s += double(std::abs(obj.m0[v])) * dipole_field_ppm(D, v, b);
    sw += double(std::abs(obj.m0[v]));
  }
  return sw > 0 ? larmor_hz_per_ppm * s / sw : 0;
}

void VoxelPhysics::terms(std::uint32_t v, const PoseFrame& f, int c0, int nc,
                         VoxelTerms& out) const {
  const FineObject& obj = *obj_;
  const Eigen::Vector3d x_s = f.A * position_of(v) + f.shift_mm;
  const std::uint16_t lab = obj.label[v];
  // With spin history the flip (B1⁺, slab profile) acts through the magnetisation it leaves
  // (spin_history.hpp): the amplitude is m0 here and the history's factor multiplies it.
  out.amp = float(effects_.spinhistory ? double(obj.m0[v]) : steady_amp(v, x_s, f));
  double df = 0;
  if (effects_.b0) {
    const double ppm = dipole_field_ppm(obj.dipole_ppm, v, f.b_object);
    df = scanner_.shim_residual_hz(x_s) + scanner_.larmor_hz_per_ppm() * ppm - df_ref_hz();
  }
  out.df_hz = float(df);
  out.decay_per_s = float(r2s_[lab]);
  out.coil.resize(size_t(nc));
  if (!effects_.coils) {
    std::fill(out.coil.begin(), out.coil.end(), std::complex<float>(1.0f));
  } else if (!coil_maps_ || !coil_maps_->lookup(x_s, c0, nc, out.coil.data())) {
    for (int c = 0; c < nc; ++c)
      out.coil[size_t(c)] = std::complex<float>(scanner_.coil_sensitivity(c0 + c, x_s));
  }
  if (effects_.gradnl) out.gradnl_mm = scanner_.gradnl_displacement_mm(x_s);
}

}  // namespace pmc::seqsim
