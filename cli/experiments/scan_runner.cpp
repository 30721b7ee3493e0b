// GCC 12 reports a false -Wrestrict inside <char_traits> for std::string concatenation (GCC bug
// 105329).
#pragma GCC diagnostic ignored "-Wrestrict"
#include "scan_runner.hpp"

#include <time.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>

#include "pmc/core/error.hpp"
#include "pmc/seqsim/fft_table.hpp"
#include "pmc/seqsim/object_cache.hpp"

namespace pmc::experiments {

namespace {

struct Fnv {
  std::uint64_t h = 1469598103934665603ull;
  void bytes(const void* p, std::size_t n) {
    const auto* c = static_cast<const unsigned char*>(p);
    for (std::size_t i = 0; i < n; ++i) h = (h ^ c[i]) * 1099511628211ull;
  }
  void num(double v) { bytes(&v, sizeof v); }
  void num(int v) { bytes(&v, sizeof v); }
  void str(const std::string& s) { bytes(s.data(), s.size()), num(int(s.size())); }
  template <class M>
  void mat(const M& m) {
    for (Eigen::Index i = 0; i < m.size(); ++i) num(double(m.data()[i]));
  }
};

void hash_scanner(Fnv& f, const phantoms::ScannerGeometry& s) {
  for (double v :
       {s.b0_tesla, s.b0_tilt_deg, s.b0_tilt_azimuth_deg, s.gravity_tilt_deg, s.b1_gradient_per_mm,
        s.b1_quadratic_per_mm2, s.shim_offset_hz, s.gradnl_strength})
    f.num(v);
  f.mat(s.b0_nominal), f.mat(s.b1_linear_per_mm), f.mat(s.shim_linear_hz_per_mm),
      f.mat(s.shim_quadratic_hz_per_mm2);
  for (const auto& c : s.coils)
    f.mat(c.centre_mm), f.mat(c.normal), f.num(c.radius_mm), f.num(c.phase_rad);
}

// The reuse fingerprint's serialisers, one per group of EngineOptions: every field in declaration
// order, hashed or named with why it is left out. The size checks fail to compile when a field is
// added to a group: hash it (or list it as left out) and update the size;
// Fingerprint.EveryEngineFieldChangesIt (tests/experiments) checks that each hashed field changes
// the fingerprint. Resources and hooks change no bit of the k-space and are not hashed.
void hash_physics(Fnv& f, const seqsim::EnginePhysics& o) {
  f.str(o.effects.str());
  f.num(o.n_coils), f.num(o.snr);
  // seed, noise_seed: the noise stage, after the noiseless k-space the fingerprint names (the seed
  // of the scan's device and tracker is ScanSpec::seed, hashed below).
}
static_assert(sizeof(seqsim::EnginePhysics) == 48,
              "EnginePhysics changed: hash the new field in hash_physics (or list it as left out) "
              "and update this size");

void hash_accuracy(Fnv& f, const seqsim::EngineAccuracy& o) {
  f.num(o.supersample), f.num(o.grid_factor), f.num(o.max_spacing_mm), f.num(o.margin_mm);
  f.num(o.kernel_width), f.num(o.sigma);
  f.str(o.fft_table ? o.fft_table->source() : std::string("rule"));
  f.num(o.readout_segments);
  for (double v :
       {o.node_rotation_deg, o.node_translation_mm, o.node_tolerance_deg, o.node_tolerance_mm})
    f.num(v);
  f.num(int(o.node_interpolation));
  f.num(o.node_reuse ? 1 : 0);
  f.num(o.history_tolerance);
  f.num(o.coil_table_mm);
  f.num(o.bake_static_pose ? 1 : 0);
  f.num(o.separable_lines ? 1 : 0);
  f.num(o.first_pose_frame ? 1 : 0);
  f.num(o.fine_grid ? 1 : 0);
  if (o.fine_grid) {
    for (int n : o.fine_grid->n) f.num(n);
    f.mat(o.fine_grid->spacing_mm), f.mat(o.fine_grid->origin_mm), f.mat(o.fine_grid->direction);
  }
}
static_assert(sizeof(seqsim::EngineAccuracy) == 280,
              "EngineAccuracy changed: hash the new field in hash_accuracy and update this size");

// threads (static partitions), grid_memory_gib (every chunk layout gives the same bits) and
// object_cache (bit-identical k-space with or without it): not hashed.
static_assert(sizeof(seqsim::EngineResources) == 32,
              "EngineResources changed: a field that changes the k-space belongs in physics or "
              "accuracy; update this size");
// defer_noise (the noise stage), progress, cancel, lines_done: not hashed.
static_assert(sizeof(seqsim::EngineHooks) == 80,
              "EngineHooks changed: a field that changes the k-space belongs in physics or "
              "accuracy; update this size");

void hash_engine(Fnv& f, const seqsim::EngineOptions& o) {
  hash_physics(f, o.physics);
  hash_accuracy(f, o.accuracy);
}

// The engine's plan of these plans, as a record of figures: the plans it references move on.
seqsim::EnginePlan engine_plan(const std::vector<const seqsim::ScanPlan*>& plans,
                               const phantoms::Phantom& phantom,
                               const phantoms::ScannerGeometry& scanner,
                               const seqsim::EngineOptions& o) {
  seqsim::EnginePlan e = seqsim::make_engine_plan(plans, phantom, scanner, o);
  e.state.reset();
  for (seqsim::EnginePlan& part : e.parts) part.state.reset();
  return e;
}

}  // namespace

double process_cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

std::uint64_t physics_fingerprint(const ScanResult& r, const ScanSpec& spec, bool with_gradients) {
  Fnv f;
  const seqsim::Protocol& p = r.plan.protocol;
  f.str(p.name);
  for (int v : p.matrix) f.num(v);
  f.mat(p.voxel_mm);
  f.num(p.readout_oversampling), f.num(int(p.line_order));
  for (double v :
       {p.tr_ms, p.te_ms, p.flip_deg, p.bandwidth_hz_per_pixel, p.slab_mm, p.slab_edge_mm})
    f.num(v);
  f.num(int(p.start)), f.num(p.dummy_trs);
  f.mat(r.plan.centre_mm);
  for (const auto& l : r.plan.lines) {
    f.num(l.tr), f.num(l.phase), f.num(l.partition), f.num(l.t_echo_s);
    f.mat(l.pose.q_scanner_from_object.coeffs()), f.mat(l.pose.d_mm);
    if (with_gradients) f.mat(l.G), f.mat(l.fov_shift_mm);
  }
  hash_scanner(f, r.scanner);
  hash_engine(f, spec.engine);
  f.bytes(&spec.seed, sizeof spec.seed);
  return f.h;
}

void ScanRunner::prepare(std::vector<PlannedScan> scans, const phantoms::Phantom& phantom) {
  scans_ = std::move(scans);
  std::vector<double> tr_loop_cpu_s;
  for (std::size_t i = 0; i < scans_.size(); ++i) {
    const double cpu0 = process_cpu_s();
    results_.push_back(run_tr_loop(scans_[i].spec));
    tr_loop_cpu_s.push_back(process_cpu_s() - cpu0);
  }
  assign_common_grids(phantom);
  object_cache_ = std::make_shared<seqsim::ObjectCache>();
  std::vector<std::uint64_t> poses;
  for (std::size_t i = 0; i < scans_.size(); ++i) {
    ScanRecord rec;
    rec.label = scans_[i].label;
    rec.tr_loop_cpu_s = tr_loop_cpu_s[i];
    rec.engine =
        engine_plan({&results_[i].plan}, phantom, results_[i].scanner, scans_[i].spec.engine);
    rec.estimate = estimate_cost(rec.engine);
    // The object cache: a scan of an earlier simulated scan's grid group (and not baked: a baked
    // scan neither uses nor evicts the entry) reuses its raster stage.
    for (std::size_t j = 0; j < i && !rec.engine.baked && !scans_[i].grid_group.empty(); ++j)
      if (scans_[j].grid_group == scans_[i].grid_group && !records_[j].engine.baked)
        rec.estimate.raster_s = 0;
    rec.fingerprint = physics_fingerprint(results_[i], scans_[i].spec);
    poses.push_back(physics_fingerprint(results_[i], scans_[i].spec, false));
    for (std::size_t j = 0; j < i; ++j)
      if (records_[j].fingerprint == rec.fingerprint && records_[j].reuse_of < 0)
        rec.reuse_of = int(j);
    // Only moving scans gain: a single-node scan pays its gather, not its fill + FFT.
    for (std::size_t j = 0; j < i && rec.reuse_of < 0 && rec.engine.nodes() > 1; ++j)
      if (poses[j] == poses[i] && records_[j].reuse_of < 0 && records_[j].shares_with < 0) {
        share(int(j), int(i), phantom);
        rec.shares_with = int(j);
        rec.estimate.raster_s = rec.estimate.fft_fill_s = 0;  // paid by scan j's engine run
        rec.estimate.history_s = 0;
        break;
      }
    records_.push_back(rec);
  }
  kept_.resize(scans_.size());
}

// Each group's scans get the grid that all of their plans together need. Only the fine grid (and
// the frame it is in) is common: each scan keeps its own engine options otherwise (a group's
// options agree in practice).
void ScanRunner::assign_common_grids(const phantoms::Phantom& phantom) {
  std::vector<std::string> groups;
  for (const auto& s : scans_)
    if (!s.grid_group.empty() &&
        std::find(groups.begin(), groups.end(), s.grid_group) == groups.end())
      groups.push_back(s.grid_group);
  for (const std::string& g : groups) {
    std::vector<std::size_t> members;
    std::vector<const seqsim::ScanPlan*> plans;
    for (std::size_t i = 0; i < scans_.size(); ++i)
      if (scans_[i].grid_group == g) members.push_back(i), plans.push_back(&results_[i].plan);
    const std::size_t first = members.front();
    // One grid is one frame: each scan, simulated alone on the group's grid, must pick the frame
    // the group's grid is chosen in (baked only if all of them bake the same pose, which the
    // group's own decision then implies: a baked group has one pose on every line). Otherwise none
    // bakes.
    seqsim::CommonGrid common =
        seqsim::common_grid(plans, phantom, results_[first].scanner, scans_[first].spec.engine);
    bool agree = true;
    for (std::size_t i : members)
      agree = agree && seqsim::common_grid({&results_[i].plan}, phantom, results_[i].scanner,
                                           scans_[i].spec.engine)
                               .baked == common.baked;
    if (!agree) {
      for (std::size_t i : members) scans_[i].spec.engine.accuracy.bake_static_pose = false;
      common =
          seqsim::common_grid(plans, phantom, results_[first].scanner, scans_[first].spec.engine);
    }
    const phantoms::Grid3& grid = common.grid;
    for (std::size_t i : members) scans_[i].spec.engine.accuracy.fine_grid = grid;
  }
}

// Scan j's engine run computes scan i too, on the fine grid that covers both scans' k.
void ScanRunner::share(int lead_scan, int companion, const phantoms::Phantom& phantom) {
  const auto j = size_t(lead_scan);
  ScanRecord& lead = records_[j];
  lead.companions.push_back(companion);
  std::vector<const seqsim::ScanPlan*> plans{&results_[j].plan};
  for (int c : lead.companions) plans.push_back(&results_[size_t(c)].plan);
  lead.engine = engine_plan(plans, phantom, results_[j].scanner, scans_[j].spec.engine);
  lead.estimate = estimate_cost(lead.engine);
}

int ScanRunner::index_of(const std::string& label) const {
  for (std::size_t i = 0; i < scans_.size(); ++i)
    if (scans_[i].label == label) return int(i);
  throw internal_error("reproduce: scan '" + label + "' was not planned");
}

bool ScanRunner::reused_later(int i) const {
  return std::ranges::any_of(records_,
                             [i](const auto& other) { return other.reuse_of == i && !other.done; });
}

ScanResult ScanRunner::run(const std::string& label, const phantoms::Phantom& phantom,
                           const std::function<void(double)>& lines_done) {
  const int i = index_of(label);
  ScanRecord& rec = records_[size_t(i)];
  if (rec.done) throw internal_error("reproduce: scan '" + label + "' was already run");
  ScanResult r = std::move(results_[size_t(i)]);
  if (rec.reuse_of >= 0) {
    const auto src = size_t(rec.reuse_of);
    if (!records_[src].done)
      throw internal_error("reproduce: scan '" + label + "' reused too early");
    // The source's noiseless k-space (with a noise role): this scan adds its own draw.
    r.kspace = kept_[src];
    ScanSpec spec = scans_[size_t(i)].spec;
    spec.keep_kspace = false;
    finish_physics(r, spec);
    rec.done = true;
    if (!reused_later(int(src))) kept_[src] = seqsim::KSpace{};
  } else if (rec.shares_with >= 0) {
    // Computed (image in place) by the engine run of the scan it shares its time nodes with.
    if (!records_[size_t(rec.shares_with)].done)
      throw internal_error("reproduce: scan '" + label +
                           "' run before the scan it shares its time nodes with");
  } else {
    run_engine(i, r, phantom, lines_done);
  }
  rec.done = true;
  // The last scan is run: no later one can reuse the cached object (~300 MB).
  if (std::all_of(records_.begin(), records_.end(), [](const ScanRecord& x) { return x.done; }))
    object_cache_->clear();
  return r;
}

void ScanRunner::run_engine(int i, ScanResult& r, const phantoms::Phantom& phantom,
                            const std::function<void(double)>& lines_done) {
  ScanRecord& rec = records_[size_t(i)];
  ScanSpec spec = scans_[size_t(i)].spec;
  spec.engine.resources.object_cache = object_cache_;
  const double n_lines = double(std::max<std::size_t>(1, r.plan.lines.size()));
  if (lines_done) spec.engine.hooks.lines_done = [&](int n) { lines_done(n / n_lines); };
  const auto wall0 = std::chrono::steady_clock::now();
  const double cpu0 = process_cpu_s();
  std::vector<ScanResult*> group{&r};
  std::vector<int> members{i};
  for (int j : rec.companions) group.push_back(&results_[size_t(j)]), members.push_back(j);
  simulate_physics(group, spec, phantom, &rec.stats);
  // Each scan's noise stage and recon; a scan that a later one reuses keeps its (noiseless)
  // k-space for it.
  for (std::size_t m = 0; m < group.size(); ++m) {
    if (reused_later(members[m])) kept_[size_t(members[m])] = group[m]->kspace;
    ScanSpec own = scans_[size_t(members[m])].spec;
    own.keep_kspace = false;
    finish_physics(*group[m], own);
  }
  rec.physics_cpu_s = process_cpu_s() - cpu0;
  rec.physics_wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
}

double ScanRunner::units(const std::string& label) const {
  const ScanRecord& r = records_[size_t(index_of(label))];
  return r.reuse_of >= 0 ? 1.0 : r.estimate.total_s();
}

double ScanRunner::estimated_cpu_s() const {
  double s = 0;
  for (const auto& r : records_)
    if (r.reuse_of < 0) s += r.estimate.total_s();
  return s;
}

double ScanRunner::mean_tr_loop_cpu_s(const std::string& prefix) const {
  double s = 0;
  int n = 0;
  for (const auto& r : records_)
    if (r.label.rfind(prefix, 0) == 0) s += r.tr_loop_cpu_s, ++n;
  return n ? s / n : 0.0;
}

std::string ScanRunner::plan_table() const {
  std::string t =
      "| scan | lines | nodes | fine grid | oversampled | chunks x (coils x segments) per chunk | "
      "per node CPU s | est. CPU s "
      "(raster / fill+FFT / gather / other) | TR loop CPU s "
      "|\n|---|---|---|---|---|---|---|---|---|\n";
  char buf[512];
  for (const auto& r : records_) {
    const auto& e = r.engine;
    const auto& c = r.estimate;
    if (r.reuse_of >= 0) {
      std::snprintf(
          buf, sizeof buf, "| %s | %d | — | — | — | — | — | 0 (same plan as %s) | %.2f |\n",
          r.label.c_str(), e.lines, records_[size_t(r.reuse_of)].label.c_str(), r.tr_loop_cpu_s);
    } else if (r.shares_with >= 0) {
      std::snprintf(buf, sizeof buf,
                    "| %s | %d | %d (shared with %s) | — | — | — | — | %.0f (gather %.0f / other "
                    "%.0f) | %.2f |\n",
                    r.label.c_str(), e.lines, e.nodes(),
                    records_[size_t(r.shares_with)].label.c_str(), c.total_s(), c.gather_s,
                    c.other_s + c.history_s, r.tr_loop_cpu_s);
    } else {
      char layout[64];
      if (e.separable)  // seqsim's separable path: no oversampled grid, every coil at once
        std::snprintf(layout, sizeof layout, "separable (%d x %d)", e.channels, e.segments);
      else
        std::snprintf(layout, sizeof layout, "%d x %d x %d", e.chunks.n_chunks(),
                      e.chunks.coils_per_chunk, e.chunks.segments_per_chunk);
      std::snprintf(
          buf, sizeof buf,
          "| %s | %d | %d%s | %s | %s | %s | %.1f | %.0f (%.0f / %.0f / %.0f / %.0f) | %.2f |\n",
          r.label.c_str(), e.lines, e.nodes(), e.history ? " + spin history's" : "",
          (grid_text(e.grid.n) + (e.baked              ? " (pose baked)"
                                  : e.first_pose_frame ? " (first pose's frame)"
                                                       : ""))
              .c_str(),
          grid_text(e.oversampled_n).c_str(), layout, c.per_node_s, c.total_s(), c.raster_s,
          c.fft_fill_s, c.gather_s, c.other_s + c.history_s, r.tr_loop_cpu_s);
    }
    t += buf;
  }
  return t;
}

std::string ScanRunner::csv() const {
  std::string s =
      "scan,lines,nodes,fine_grid,oversampled,chunks,coils_per_chunk,segments,reuse_of,est_cpu_s,"
      "est_fft_fill_s,"
      "est_gather_s,tr_loop_cpu_s,physics_cpu_s,physics_wall_s,cpu_raster_s,cpu_fill_s,cpu_fft_s,"
      "cpu_gather_s,"
      "object_reused,shares_nodes_with,history_nodes\n";
  char buf[512];
  for (const auto& r : records_) {
    const auto& e = r.engine;
    const auto& st = r.stats;
    // The nodes the spin history added when the scan's engine ran (empty: none ran, or no history).
    const std::string history = e.history && r.reuse_of < 0 && r.shares_with < 0 && r.done
                                    ? std::to_string(st.history_nodes)
                                    : "";
    std::snprintf(
        buf, sizeof buf,
        "%s,%d,%d,%s,%s,%d,%d,%d,%s,%.1f,%.1f,%.1f,%.3f,%.2f,%.2f,%.2f,%.2f,%.2f,%.2f,%d,%s,%s\n",
        r.label.c_str(), e.lines, e.nodes(), grid_text(e.grid.n).c_str(),
        grid_text(e.oversampled_n).c_str(), e.chunks.n_chunks(), e.chunks.coils_per_chunk,
        e.segments, r.reuse_of >= 0 ? records_[size_t(r.reuse_of)].label.c_str() : "",
        r.estimate.total_s(), r.estimate.fft_fill_s, r.estimate.gather_s, r.tr_loop_cpu_s,
        r.physics_cpu_s, r.physics_wall_s, st.cpu_raster, st.cpu_fill, st.cpu_fft, st.cpu_gather,
        st.object_reused ? 1 : 0,
        r.shares_with >= 0 ? records_[size_t(r.shares_with)].label.c_str() : "", history.c_str());
    s += buf;
  }
  return s;
}

}  // namespace pmc::experiments
