#include "pmc/seqsim/object_cache.hpp"

#include <typeinfo>

#include "coil_maps.hpp"

namespace pmc::seqsim {

namespace {

// Appends values as their bytes: two keys are equal exactly when every value is, bitwise.
struct KeyWriter {
  std::string out;
  void bytes(const void* p, std::size_t n) { out.append(static_cast<const char*>(p), n); }
  void num(double v) { bytes(&v, sizeof v); }
  void num(int v) { bytes(&v, sizeof v); }
  void str(const std::string& s) { num(int(s.size())), out += s; }
  template <class M>
  void mat(const M& m) {
    for (Eigen::Index i = 0; i < m.size(); ++i) num(double(m.data()[i]));
  }
};

// The texture is code: its type names the callable (a function pointer's address too), and its
// values on a fixed 9³ lattice inside the bounds (offset from the cell centres, off symmetry
// planes) tell textures of one type with other captured parameters apart.
void write_texture(KeyWriter& w, const phantoms::Phantom& p) {
  w.num(p.pd_texture ? 1 : 0);
  if (!p.pd_texture) return;
  w.str(p.pd_texture.target_type().name());
  using Fn = double (*)(const Eigen::Vector3d&);
  if (const Fn* f = p.pd_texture.target<Fn>()) w.bytes(f, sizeof *f);
  const Eigen::AlignedBox3d box = p.bounds_mm();
  constexpr int kN = 9;
  for (int k = 0; k < kN; ++k)
    for (int j = 0; j < kN; ++j)
      for (int i = 0; i < kN; ++i) {
        const Eigen::Vector3d u((i + 0.37) / kN, (j + 0.61) / kN, (k + 0.29) / kN);
        w.num(p.pd_texture(box.min() + u.cwiseProduct(box.sizes())));
      }
}

void write_phantom(KeyWriter& w, const phantoms::Phantom& p) {
  w.str(p.name);
  w.num(p.additive ? 1 : 0), w.num(p.texture_tissue);
  w.num(int(p.tissues.size()));
  for (const phantoms::Tissue& t : p.tissues) {
    w.str(t.name);
    for (double v : {t.pd, t.t1_ms, t.t2star_ms, t.chi_ppm}) w.num(v);
  }
  w.num(int(p.primitives.size()));
  for (const phantoms::Primitive& q : p.primitives) {
    w.num(int(q.kind)), w.num(q.tissue), w.num(q.amplitude);
    w.mat(q.centre_mm), w.mat(q.semi_axes_mm), w.mat(q.R_object_from_local);
  }
  write_texture(w, p);
}

}  // namespace

std::string object_key(const ScanPlan& plan, const phantoms::Phantom& phantom,
                       const phantoms::ScannerGeometry& scanner, const EngineOptions& o,
                       const phantoms::Grid3& grid, int n_channels) {
  KeyWriter w;
  write_phantom(w, phantom);
  for (int n : grid.n) w.num(n);
  w.mat(grid.spacing_mm), w.mat(grid.origin_mm), w.mat(grid.direction);
  w.num(o.accuracy.supersample);
  for (double v : steady_state_values(phantom, plan.protocol)) w.num(v);
  w.num(o.physics.effects.b0 ? 1 : 0);
  w.num(o.physics.effects.spinhistory ? 1 : 0);  // the tissue shares
  const bool table = o.physics.effects.coils && o.accuracy.coil_table_mm > 0;
  w.num(table ? 1 : 0);
  if (table) {
    w.num(n_channels), w.num(o.accuracy.coil_table_mm), w.mat(plan.centre_mm);
    for (int c = 0; c < n_channels && c < int(scanner.coils.size()); ++c) {
      const phantoms::CoilElement& e = scanner.coils[size_t(c)];
      w.mat(e.centre_mm), w.mat(e.normal), w.num(e.radius_mm), w.num(e.phase_rad);
    }
  }
  return std::move(w.out);
}

int ObjectCache::hits() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return hits_;
}

int ObjectCache::misses() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return misses_;
}

void ObjectCache::clear() {
  std::lock_guard<std::mutex> lock(mutex_);
  entry_ = {};
  key_.clear();
}

ScanObject scan_object(const ScanPlan& plan, const phantoms::Phantom& phantom,
                       const phantoms::ScannerGeometry& scanner, const EngineOptions& o,
                       const phantoms::Grid3& grid, int n_channels, bool cacheable) {
  auto build = [&] {
    auto obj = std::make_shared<const FineObject>(build_fine_object(plan, phantom, o, grid));
    return SharedObject{
        obj, make_coil_table(grid, scanner, o.physics.effects, n_channels, plan.centre_mm,
                             o.accuracy.coil_table_mm, o.resources.threads)};
  };
  bool reused = false;
  const SharedObject shared =
      cacheable && o.resources.object_cache
          ? o.resources.object_cache->get(object_key(plan, phantom, scanner, o, grid, n_channels),
                                          build, reused)
          : build();
  ScanObject s{shared.object,
               VoxelPhysics(*shared.object, phantom, scanner, plan.protocol, o.physics.effects,
                            n_channels, plan.centre_mm, shared.coil_table),
               reused};
  const PoseFrame ref = s.physics.frame(plan.lines.front().pose, plan.lines.front().G);
  s.physics.set_df_ref_hz(
      mean_object_field_hz(*shared.object, ref.b_object, scanner.larmor_hz_per_ppm()));
  return s;
}

}  // namespace pmc::seqsim
