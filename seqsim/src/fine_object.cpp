#include "pmc/seqsim/fine_object.hpp"

#include <algorithm>
#include <cmath>

#include "coil_maps.hpp"
#include "effect_units.hpp"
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

VoxelPhysics::VoxelPhysics(const FineObject& obj, const phantoms::Phantom& phantom,
                           const phantoms::ScannerGeometry& scanner, const Protocol& protocol,
                           const Effects& effects, int n_channels, const Eigen::Vector3d& centre_mm,
                           std::shared_ptr<const detail::CoilMaps> coil_table)
    : obj_(&obj), effects_(effects), n_channels_(n_channels), centre_mm_(centre_mm) {
  check_channels(scanner, effects, n_channels);
  detail::for_each_unit([&](auto u) {
    using U = decltype(u);
    if (effects.*U::flag && U::sets_coil) coil_set_ = true;
  });
  detail::VoxelTables& t = tables_;
  t.scanner = &scanner;
  t.te_s = protocol.te_ms * 1e-3;
  t.flip_rad = protocol.flip_deg * M_PI / 180;
  t.slab_mm = protocol.slab_mm;
  t.slab_edge_mm = protocol.slab_edge_mm;
  t.coil_maps = std::move(coil_table);
  for (const auto& tissue : phantom.tissues) {
    t.e1.push_back(tissue.t1_ms > 0 ? std::exp(-protocol.tr_ms / tissue.t1_ms) : 0.0);
    t.ernst_nominal.push_back(detail::ernst(t.flip_rad, t.e1.back()));  // B1 ratio's denominator
    t.r2s.push_back(tissue.t2star_ms > 0 ? 1e3 / tissue.t2star_ms : 0.0);
  }
}

VoxelPhysics VoxelPhysics::with_object(const FineObject& obj) const {
  VoxelPhysics p(*this);
  p.obj_ = &obj;
  return p;
}

PoseFrame VoxelPhysics::frame(const phantoms::Pose& pose, const Eigen::Matrix3d& G,
                              const Eigen::Vector3d& fov_shift_mm) const {
  PoseFrame f;
  f.A = pose.q_scanner_from_object.normalized().toRotationMatrix();
  f.shift_mm = centre_mm_ - f.A * centre_mm_ + pose.d_mm;
  f.b_object = f.A.transpose() * tables_.scanner->b0_direction();
  f.slab_normal_scanner = G.col(2);
  f.slab_normal_object = f.A.transpose() * f.slab_normal_scanner;
  f.fov_shift_mm = fov_shift_mm;
  f.slab_offset_mm = f.slab_normal_scanner.dot(fov_shift_mm);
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

detail::VoxelSite VoxelPhysics::site(std::uint32_t v, const PoseFrame& f) const {
  return detail::VoxelSite{*this, tables_, v, obj_->label[v], f.A * position_of(v) + f.shift_mm, f};
}

double VoxelPhysics::flip_scale(std::uint32_t v, const PoseFrame& f) const {
  const detail::VoxelSite s = site(v, f);
  double scale = 1.0;
  detail::for_each_unit([&](auto u) {
    using U = decltype(u);
    if (effects_.*U::flag) scale *= U::flip(s);
  });
  return scale;
}

namespace {
double steady_of(const Effects& e, double m0, const detail::VoxelSite& s) {
  double amp = m0;
  detail::for_each_unit([&](auto u) {
    using U = decltype(u);
    if (e.*U::flag) amp *= U::steady(s);
  });
  return amp;
}
}  // namespace

double VoxelPhysics::steady_amp(std::uint32_t v, const PoseFrame& f) const {
  return steady_of(effects_, double(obj_->m0[v]), site(v, f));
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
  detail::VoxelSite s = site(v, f);
  s.c0 = c0;
  s.nc = nc;
  // With spin history the flip factors act through the magnetisation they leave
  // (spin_history.hpp): the amplitude is m0 here and the history's factor multiplies it.
  const double m0 = double(obj_->m0[v]);
  out.amp = float(effects_.spinhistory ? m0 : steady_of(effects_, m0, s));
  out.df_hz = 0;
  out.decay_per_s = 0;
  out.gradnl_mm.setZero();
  out.coil.resize(size_t(nc));
  if (!coil_set_) std::fill(out.coil.begin(), out.coil.end(), std::complex<float>(1.0f));
  detail::for_each_unit([&](auto u) {
    using U = decltype(u);
    if (effects_.*U::flag) U::terms(s, out);
  });
}

}  // namespace pmc::seqsim
