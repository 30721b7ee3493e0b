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
  const Eigen::Vector3d extent = box.sizes() + Eigen::Vector3d::Constant(2 * o.margin_mm);
  Eigen::Vector3d h;
  std::array<int, 3> n{};
  for (int a = 0; a < 3; ++a) {
    h[a] = std::min(1.0 / (o.grid_factor * kmax[a]), o.max_spacing_mm);
    n[size_t(a)] = std::max(2, int(std::ceil(extent[a] / h[a])) + 1);
  }
  return phantoms::Grid3::centred(n, h, box.center());
}

FineObject build_fine_object(const ScanPlan& plan, const phantoms::Phantom& phantom,
                             const EngineOptions& o, const phantoms::Grid3& grid) {
  FineObject obj;
  obj.grid = grid;
  obj.supersample = o.supersample;
  obj.m0 = phantoms::rasterize(phantom, grid, steady_state_values(phantom, plan.protocol),
                               o.supersample, true);
  const std::vector<int> labels = phantoms::rasterize_labels(phantom, grid);
  obj.label.resize(labels.size());
  for (size_t v = 0; v < labels.size(); ++v) obj.label[v] = std::uint16_t(labels[v]);
  for (size_t v = 0; v < obj.m0.size(); ++v)
    if (obj.m0[v] != 0.0f) obj.active.push_back(std::uint32_t(v));
  if (o.effects.b0) obj.dipole_ppm = dipole_maps(phantom, grid, o.threads);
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

PoseFrame VoxelPhysics::frame(const phantoms::Pose& pose) const {
  PoseFrame f;
  f.A = pose.q_scanner_from_object.normalized().toRotationMatrix();
  f.shift_mm = centre_mm_ - f.A * centre_mm_ + pose.d_mm;
  f.b_object = f.A.transpose() * scanner_.b0_direction();
  return f;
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
  const phantoms::Grid3& g = obj.grid;
  const int i = int(v % std::uint32_t(g.n[0])),
            j = int((v / std::uint32_t(g.n[0])) % std::uint32_t(g.n[1])),
            k = int(v / (std::uint32_t(g.n[0]) * std::uint32_t(g.n[1])));
  Eigen::Vector3d x_o = g.position_mm(i, j, k);
  if (!obj.origin_offset_mm.empty()) x_o += obj.origin_offset_mm[v].cast<double>();
  const Eigen::Vector3d x_s = f.A * x_o + f.shift_mm;
  const std::uint16_t lab = obj.label[v];
  double amp = obj.m0[v];
  if (effects_.b1 && e1_[lab] > 0)
    amp *= ernst(flip_rad_ * scanner_.b1_scale(x_s), e1_[lab]) / ernst_nominal_[lab];
  if (effects_.slab) {
    // Ideal profile, partial volume over the voxel's extent along scanner z.
    const double half =
        0.5 * (std::abs(f.A(2, 0)) * g.spacing_mm.x() + std::abs(f.A(2, 1)) * g.spacing_mm.y() +
               std::abs(f.A(2, 2)) * g.spacing_mm.z());
    const double inside = (0.5 * slab_mm_ - std::abs(x_s.z())) / (2 * half) + 0.5;
    amp *= std::clamp(inside, 0.0, 1.0);
  }
  out.amp = float(amp);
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
