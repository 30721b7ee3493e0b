// Production path: fine object grid → per time node and coil chunk: weighted bases (channels ×
// readout time segments) → a pruned FFT of the rows the node reads → kernel gathers at exact
// object-frame k for the lines around the node, weighted by their pose share of it
// (time_nodes.hpp).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>

#include "gradnl_warp.hpp"
#include "node_work.hpp"
#include "noise.hpp"
#include "parallel.hpp"
#include "pmc/core/error.hpp"
#include "pmc/core/limits.hpp"
#include "pmc/seqsim/fine_object.hpp"
#include "pmc/seqsim/nufft.hpp"
#include "pmc/seqsim/object_cache.hpp"
#include "separable.hpp"
#include "sim_frame.hpp"
#include "spin_history.hpp"
#include "stage.hpp"
#include "time_nodes.hpp"

namespace pmc::seqsim {

namespace {

using detail::Chunk;
using detail::LineWeight;
using detail::Segments;
using detail::Stage;
using detail::Target;

std::string stage_text(const EngineStats& st) {
  char buf[400];
  std::snprintf(buf, sizeof buf,
                "engine: stage wall/cpu s: raster+maps %.2f/%.2f, fill %.2f/%.2f, fft %.2f/%.2f, "
                "gather %.2f/%.2f",
                st.seconds_raster, st.cpu_raster, st.seconds_fill, st.cpu_fill, st.seconds_fft,
                st.cpu_fft, st.seconds_gather, st.cpu_gather);
  std::string text = buf;
  if (st.object_reused) text += " (object reused)";
  if (st.cpu_history > 0 || st.seconds_history > 0) {
    std::snprintf(buf, sizeof buf, ", spin history nodes %.2f/%.2f (%d nodes, max deviation %.3g)",
                  st.seconds_history, st.cpu_history, st.history_nodes, st.history_max_deviation);
    text += buf;
  }
  if (st.cpu_gradnl > 0 || st.seconds_gradnl > 0) {
    std::snprintf(buf, sizeof buf, ", gradnl warp %.2f/%.2f", st.seconds_gradnl, st.cpu_gradnl);
    text += buf;
  }
  return text;
}

void check_options(const EngineOptions& o) {
  if (o.physics.effects.noise && !(std::isfinite(o.physics.snr) && o.physics.snr > 0))
    throw bad_input("engine: snr=" + std::to_string(o.physics.snr) +
                    " must be a finite number > 0");
  if (o.accuracy.readout_segments < 1 || o.accuracy.readout_segments > core::kMaxReadoutSegments)
    throw bad_input("engine: readout_segments=" + std::to_string(o.accuracy.readout_segments) +
                    " must be in " + core::range_text(core::kMaxReadoutSegments));
  if (!(o.accuracy.node_rotation_deg > 0) || !(o.accuracy.node_translation_mm > 0) ||
      !(o.accuracy.node_tolerance_deg > 0) || !(o.accuracy.node_tolerance_mm > 0))
    throw bad_input(
        "engine: node_rotation_deg, node_translation_mm, node_tolerance_deg and node_tolerance_mm "
        "must be > 0");
  if (!(o.resources.grid_memory_gib > 0) || !std::isfinite(o.resources.grid_memory_gib))
    throw bad_input("engine: grid_memory_gib=" + std::to_string(o.resources.grid_memory_gib) +
                    " must be a finite number > 0");
  if (o.accuracy.supersample < 1 || o.accuracy.supersample > 8)
    throw bad_input("engine: supersample=" + std::to_string(o.accuracy.supersample) +
                    " must be in 1..8");
}

// One node: per chunk fill, FFT, gather of the node's lines into the output of every target (plans
// of the same poses share the node's grids). The last chunk gathers in blocks of lines in time
// order, so that lines become final (and a cancel is seen) within a node too — a stationary scan
// is a single node.
struct NodeRun {
  static constexpr size_t kBlock = 256;  // lines
  const std::vector<Target>& targets;
  const VoxelPhysics& physics;
  const EngineOptions& o;
  const Segments& seg;
  const std::vector<Chunk>& chunks;
  Nufft3& nufft;
  EngineStats& st;
  const detail::TimeNodes& nodes;
  detail::GradnlWarp* gradnl;  // null without gradient nonlinearity
  detail::SeparableNode*
      separable;  // non-null: every line runs along the object's x axis (separable.hpp)
  detail::SpinHistory* history;  // null without spin history
  // Spin history with node reuse (EnginePlan::history_split): the weight sets carry the steady
  // state of their flips, and the deviation's own nodes (non-null, maybe none) the rest.
  const detail::TimeNodes* deviation = nullptr;
  std::unique_ptr<detail::FlipCache> pose_flips{};  // the deviation nodes' pass along the pose
  detail::NodeWeights weights{};                    // reused by every node
  // Spin history: the flips of the previous and this node's frame, the factors of this node.
  std::array<detail::Flips, 2> flips{};
  int flips_cur = 0;
  std::vector<float> factors{}, mapped{};
  std::vector<std::int32_t> dense_truth{};
  std::vector<std::int32_t> dense{};  // fine voxel → active index of dense_of (detail::dense_index)
  const FineObject* dense_of = nullptr;
  std::vector<int> done_after{};  // per weight set, the leading lines complete after it

  bool cancelled() const { return o.hooks.cancel && o.hooks.cancel->load(); }
  int n_lines_complete() const { return targets.front().ks->n_lines_complete; }
  void complete(int lines) {
    if (lines <= n_lines_complete()) return;
    for (const Target& t : targets) t.ks->n_lines_complete = lines;
    if (o.hooks.lines_done) o.hooks.lines_done(lines);
  }
  // The rows every target's lines read (their union); empty: all rows.
  std::vector<std::uint8_t> rows_read(const std::vector<LineWeight>& lines) const {
    std::vector<std::uint8_t> rows;
    for (const Target& t : targets) {
      const std::vector<std::uint8_t> r = detail::rows_read(nufft, *t.plan, physics, lines);
      if (rows.empty())
        rows = r;
      else
        for (size_t q = 0; q < rows.size(); ++q) rows[q] |= r[q];
    }
    return rows;
  }
  // Per target, the samples that chunks of part of a coil's segments hand on (gather_lines); none
  // for chunks of whole coils.
  std::vector<std::vector<std::complex<float>>> carry_for(size_t n_lines) const {
    if (chunks.front().all_segments(int(seg.t_s.size()))) return {};
    const size_t per_line =
        size_t(targets.front().plan->protocol.n_readout()) * size_t(chunks.front().stride);
    return std::vector<std::vector<std::complex<float>>>(
        targets.size(), std::vector<std::complex<float>>(n_lines * per_line));
  }
  // One chunk's share of the node's lines; the last chunk's in blocks that complete lines. False:
  // cancelled.
  bool gather(const Chunk& ch, bool last, const std::vector<LineWeight>& lines,
              std::vector<std::vector<std::complex<float>>>& carry, int final_lines) {
    const size_t per_line = size_t(targets.front().plan->protocol.n_readout()) * size_t(ch.stride);
    for (size_t q0 = 0; q0 < lines.size(); q0 += last ? kBlock : lines.size()) {
      const size_t q1 = last ? std::min(lines.size(), q0 + kBlock) : lines.size();
      {
        Stage s(st.seconds_gather, st.cpu_gather);
        for (size_t t = 0; t < targets.size(); ++t)
          detail::gather_lines(nufft, *targets[t].plan, physics, lines.data() + q0, int(q1 - q0),
                               ch, seg, o.resources.threads, *targets[t].ks,
                               carry.empty() ? nullptr : carry[t].data() + q0 * per_line);
      }
      if (!last) continue;
      complete(std::min(lines[q1 - 1].line + 1, final_lines));
      if (q1 < lines.size() && cancelled()) return false;
    }
    return true;
  }
  // The factors for the node's object: the apparent object's voxel under gradnl takes the
  // history of the voxel its signal comes from.
  const float* for_object(const VoxelPhysics& node_physics) {
    if (&node_physics.object() == &physics.object()) return factors.data();
    if (dense_truth.empty()) detail::dense_index(physics.object(), dense_truth);
    detail::map_history(physics.object(), dense_truth, node_physics.object(), factors, mapped);
    return mapped.data();
  }
  // The history's factor per active voxel at node i (advanced from node i−1), or null; with the
  // deviation on nodes of its own, the steady state's at the set's flips.
  const float* history_at(size_t i, const PoseFrame& f, const VoxelPhysics& node_physics) {
    if (!history) return nullptr;
    if (deviation) {
      history->flips(f, flips[0]);
      history->steady_factors(flips[0], factors);
      return for_object(node_physics);
    }
    const ScanPlan& plan = *targets.front().plan;
    if (i == 0) {
      history->flips(f, flips[0]);
      history->start(flips[0], plan.protocol.start, plan.protocol.dummy_trs);
      flips_cur = 0;
    } else {
      const bool same = nodes.frame_line[i] == nodes.frame_line[i - 1];
      const int prev = flips_cur;
      if (!same) {
        flips_cur = 1 - flips_cur;
        history->flips(f, flips[size_t(flips_cur)]);
      }
      detail::advance_history(plan, nodes, i - 1, flips[size_t(prev)], flips[size_t(flips_cur)],
                              *history);
    }
    history->factors(flips[size_t(flips_cur)], factors);
    return for_object(node_physics);
  }
  // The deviation H − H_steady at deviation node k, the history advanced to its line along the
  // pose nodes.
  const float* deviation_at(size_t k, const VoxelPhysics& node_physics) {
    const ScanPlan& plan = *targets.front().plan;
    if (!pose_flips)
      pose_flips = std::make_unique<detail::FlipCache>(plan, nodes, physics, *history);
    if (k == 0)
      history->start(pose_flips->at(0), plan.protocol.start, plan.protocol.dummy_trs);
    else
      detail::excite_lines(nodes, deviation->lines[k - 1], deviation->lines[k], *pose_flips,
                           *history);
    detail::line_deviation(nodes, deviation->lines[k], *pose_flips, *history, factors);
    return for_object(node_physics);
  }
  // Weight set q (one node, or with node reuse every node at its pose): its weights, filled and
  // transformed once, gathered into every line its nodes share.
  void node(int q) {
    const ScanPlan& plan = *targets.front().plan;
    const size_t i = detail::nodes_of_set(nodes, q).front();
    const PoseFrame f = detail::node_frame(plan, nodes, i, physics);
    // Lines that still wait for a later set's share are not complete.
    run(f, detail::set_lines(nodes, int(plan.lines.size()), q), done_after[size_t(q)],
        [&](const VoxelPhysics& np) { return history_at(i, f, np); });
  }
  // Deviation node k (after every weight set): the lines up to its own are then complete.
  void deviation_node(size_t k) {
    const ScanPlan& plan = *targets.front().plan;
    const int n = int(plan.lines.size());
    const PoseFrame f = detail::node_frame(plan, *deviation, k, physics);
    run(f, detail::node_lines(*deviation, n, k),
        k + 1 == deviation->lines.size() ? n : deviation->lines[k] + 1,
        [&](const VoxelPhysics& np) { return deviation_at(k, np); });
  }
  // One node's weights at frame f with the history's factors h(object), filled and transformed
  // once, gathered into `lines` with their weights; final_lines: the leading lines then complete.
  template <class Factors>
  void run(const PoseFrame& f, const std::vector<LineWeight>& lines, int final_lines,
           Factors&& factors_for) {
    const VoxelPhysics* node_physics = &physics;
    if (gradnl) {
      Stage s(st.seconds_gradnl, st.cpu_gradnl);
      node_physics = &gradnl->at(f);  // the node's apparent object; per-scan tables shared
    }
    {
      Stage s(st.seconds_fill, st.cpu_fill);
      const float* h = factors_for(*node_physics);
      detail::node_weights(nufft, *node_physics, f, targets.front().ks->n_coils, seg,
                           o.resources.threads, weights, h);
      if (gradnl ||
          dense_of != &node_physics->object()) {  // gradnl's apparent object changes per node
        detail::dense_index(node_physics->object(), dense);
        dense_of = &node_physics->object();
      }
    }
    if (separable) {
      const bool finished =
          separable->run(targets, *node_physics, weights, dense, lines, kBlock, st, [&](int line) {
            complete(std::min(line + 1, final_lines));
            return !cancelled();
          });
      if (finished) complete(final_lines);
      return;
    }
    // Only the rows the node's lines read are transformed: a moving node's narrow band, and for a
    // single node still about half the z rows when the partitions are coarser than the fine grid
    // (fig9: 4 mm partitions against its 2 mm z spacing). Same values on those rows as unpruned.
    const std::vector<std::uint8_t> rows = rows_read(lines);
    std::vector<std::vector<std::complex<float>>> carry = carry_for(lines.size());
    for (size_t c = 0; c < chunks.size(); ++c) {
      {
        // The chunk's bases are filled from the weights inside the first pass (fft stage).
        Stage s(st.seconds_fft, st.cpu_fft);
        const detail::NodeSource source(weights, chunks[c], dense, nufft.n(), nufft.oversampled(),
                                        nufft.n_bases());
        if (rows.empty())
          nufft.transform(&source);
        else
          nufft.transform(rows.data(), Nufft3::PassOrder::automatic, &source);
      }
      if (!gather(chunks[c], c + 1 == chunks.size(), lines, carry, final_lines)) return;
    }
    complete(final_lines);
  }
};

// Whether the slab can be below 1 on the object on some line of these plans (margin: a fine voxel's
// half diagonal and half extent at the 2 mm cap): it then weighs the voxels by G, and its frame
// joins the pose the time nodes follow.
bool slab_reaches(const std::vector<const ScanPlan*>& plans, const phantoms::Phantom& phantom,
                  const EngineOptions& o) {
  return o.physics.effects.slab &&
         detail::slab_reaches_object(plans, phantom, std::sqrt(3.0) * o.accuracy.max_spacing_mm);
}

std::string grid_text(const std::array<int, 3>& n) {
  return std::to_string(n[0]) + "x" + std::to_string(n[1]) + "x" + std::to_string(n[2]);
}

}  // namespace

namespace {

// Plans that share their time nodes: same protocol, centre and poses at the same echo times.
void check_shared(const std::vector<const ScanPlan*>& plans) {
  if (plans.empty() || !plans.front() || plans.front()->lines.empty())
    throw internal_error("engine: the scan plan has no lines");
  const ScanPlan& a = *plans.front();
  for (size_t j = 1; j < plans.size(); ++j) {
    const ScanPlan& b = *plans[j];
    bool same = b.lines.size() == a.lines.size() && b.protocol.name == a.protocol.name &&
                b.protocol.matrix == a.protocol.matrix && b.centre_mm == a.centre_mm;
    for (size_t l = 0; same && l < a.lines.size(); ++l)
      same = a.lines[l].t_echo_s == b.lines[l].t_echo_s && a.lines[l].phase == b.lines[l].phase &&
             a.lines[l].partition == b.lines[l].partition &&
             a.lines[l].pose.q_scanner_from_object.coeffs() ==
                 b.lines[l].pose.q_scanner_from_object.coeffs() &&
             a.lines[l].pose.d_mm == b.lines[l].pose.d_mm;
    if (!same)
      throw internal_error(
          "engine: plan " + std::to_string(j) +
          " of a shared simulation differs from plan 0 in protocol, encoding or poses (only the "
          "gradient rotations and FOV shifts may differ)");
  }
}

bool gradient_frames_differ(const std::vector<const ScanPlan*>& plans) {
  for (size_t j = 1; j < plans.size(); ++j)
    for (size_t l = 0; l < plans[0]->lines.size(); ++l)
      if (plans[j]->lines[l].G != plans[0]->lines[l].G ||
          plans[j]->lines[l].fov_shift_mm != plans[0]->lines[l].fov_shift_mm)
        return true;
  return false;
}

void finish_kspace(KSpace& ks, const EngineOptions& o, double noise_sd) {
  // Lines after the last complete one hold a partial share of a node: a cancelled scan returns
  // zeros there.
  const size_t per_line = size_t(ks.n_coils) * size_t(ks.n_samples);
  std::fill(ks.data.begin() + std::ptrdiff_t(size_t(ks.n_lines_complete) * per_line), ks.data.end(),
            std::complex<float>());
  if (o.physics.effects.noise) {
    ks.noise_sd = noise_sd;
    if (!o.hooks.defer_noise) add_receiver_noise(ks, o.physics.noise_seed.value_or(o.physics.seed));
  }
}

int simulated_channels(const EngineOptions& o) {
  if (!o.physics.effects.coils) return 1;
  if (o.physics.n_coils < 1 || o.physics.n_coils > core::kMaxCoils)
    throw bad_input("engine: coils=" + std::to_string(o.physics.n_coils) + " must be in " +
                    core::range_text(core::kMaxCoils));
  return o.physics.n_coils;
}

int simulated_segments(const EngineOptions& o) {
  // Readout segments for the factors that change along the readout (effect_units.hpp's Depends).
  return (o.physics.effects.depends() & kDependsReadoutTime) ? o.accuracy.readout_segments : 1;
}

}  // namespace

namespace detail {

struct PlanState {
  const phantoms::ScannerGeometry* scanner = nullptr;
  EngineOptions options;
  std::unique_ptr<SimFrame> frame;  // the frame to discretise in (null for a plan of parts)
  TimeNodes nodes;                  // the pose's
  TimeNodes plain;                  // history_split: the pose's without reuse (the fallback)
};

}  // namespace detail

int EnginePlan::nodes() const {
  if (parts.empty())
    return history_split       ? path_nodes
           : node_sets.empty() ? int(node_lines.size())
                               : 1 + *std::max_element(node_sets.begin(), node_sets.end());
  int n = 0;
  for (const EnginePlan& p : parts) n += p.nodes();
  return n;
}

EnginePlan make_engine_plan(const std::vector<const ScanPlan*>& plans,
                            const phantoms::Phantom& phantom,
                            const phantoms::ScannerGeometry& scanner, const EngineOptions& o) {
  check_options(o);
  check_shared(plans);
  auto state = std::make_shared<detail::PlanState>();
  state->scanner = &scanner;
  state->options = o;
  EnginePlan e;
  e.n_plans = int(plans.size());
  e.lines = int(plans.front()->lines.size());
  e.samples = plans.front()->protocol.n_readout();
  e.channels = simulated_channels(o);
  e.segments = simulated_segments(o);
  e.history = (o.physics.effects.depends() & kDependsHistory) != 0;
  // The frame to discretise in: the object frame, or the plans' one static pose baked into the
  // phantom.
  state->frame = std::make_unique<detail::SimFrame>(plans, phantom, scanner, o);
  const detail::SimFrame& frame = *state->frame;
  e.grid = frame.grid(o);
  e.object_frame_n = frame.object_frame_need().n;
  e.baked = frame.baked();
  e.first_pose_frame = frame.first_pose();
  const bool reaches = slab_reaches(frame.plans(), frame.phantom(), o);
  // Plans that differ in G cannot share a node's weights when an effect that depends on G reaches
  // the object (the slab, and the spin history through it: its profile lies along G·ẑ).
  if (reaches && (o.physics.effects.depends() & kDependsGradientFrame) &&
      gradient_frames_differ(frame.plans())) {
    // One fine grid for all of them, as a shared run would use; each plan its own nodes.
    EngineOptions each = o;
    each.accuracy.fine_grid = e.grid;
    each.accuracy.first_pose_frame = e.first_pose_frame;  // the grid's frame
    for (const ScanPlan* p : plans)
      e.parts.push_back(make_engine_plan({p}, phantom, scanner, each));
    const EnginePlan& first = e.parts.front();
    e.oversampled_n = first.oversampled_n;
    e.chunks = first.chunks;
    e.separable = std::all_of(e.parts.begin(), e.parts.end(),
                              [](const EnginePlan& p) { return p.separable; });
    e.slab_frame = true;
    e.gathered_lines = first.gathered_lines;
    e.gathered_along_x = first.gathered_along_x;
    for (const EnginePlan& p : e.parts) e.phase_slots += p.phase_slots;
    state->frame.reset();
    e.state = std::move(state);
    return e;
  }
  const ScanPlan& plan = *frame.plans().front();
  detail::NodeRule rule = detail::node_rule(o);
  rule.slab_frame = e.slab_frame = reaches;
  state->nodes = detail::make_time_nodes(plan, rule, o.physics.effects.pose_dependent());
  // The history's factor depends on the path: with reuse, its deviation from the steady state
  // takes nodes of its own (docs/engine.md, "Spin history with node reuse"), when reuse gains.
  if (e.history && rule.reuse) {
    e.history_split = detail::weight_sets(state->nodes) < int(state->nodes.lines.size());
    rule.reuse = false;
    detail::TimeNodes plain =
        detail::make_time_nodes(plan, rule, o.physics.effects.pose_dependent());
    e.path_nodes = int(plain.lines.size());
    (e.history_split ? state->plain : state->nodes) = std::move(plain);
  }
  const detail::TimeNodes& nodes = state->nodes;
  e.node_lines = nodes.lines;
  e.node_sets = nodes.pool;
  // Every line along the object's x axis (a truth-corrected or still, unrotated scan): the
  // separable path, which needs no oversampled grid (separable.hpp).
  e.separable = o.accuracy.separable_lines && detail::lines_along_object_x(frame.plans());
  e.chunks = chunk_layout(e.grid.n, o, e.channels, e.segments);
  e.oversampled_n = Nufft3::oversampled_size(e.grid.n, o.accuracy.sigma, o.accuracy.kernel_width,
                                             o.accuracy.fft_table.get());
  for (int l = 0; l < e.lines; ++l) {
    const int g = detail::gathers_of(nodes, l);
    e.gathered_lines += g;
    if (detail::readout_along_x(plan.protocol, plan.lines[size_t(l)])) e.gathered_along_x += g;
  }
  for (int q = 0; q < detail::weight_sets(nodes); ++q) {
    std::vector<int> phases;
    for (const LineWeight& lw : detail::set_lines(nodes, e.lines, q))
      phases.push_back(plan.lines[size_t(lw.line)].phase);
    std::sort(phases.begin(), phases.end());
    e.phase_slots += long(std::unique(phases.begin(), phases.end()) - phases.begin());
  }
  e.state = std::move(state);
  return e;
}

namespace {

void add_stats(EngineStats& total, const EngineStats& st) {
  total.n_nodes += st.n_nodes;
  total.history_nodes += st.history_nodes;
  total.history_max_deviation = std::max(total.history_max_deviation, st.history_max_deviation);
  for (auto [sum, add] : {std::pair{&total.seconds_raster, st.seconds_raster},
                          {&total.cpu_raster, st.cpu_raster},
                          {&total.seconds_fill, st.seconds_fill},
                          {&total.cpu_fill, st.cpu_fill},
                          {&total.seconds_fft, st.seconds_fft},
                          {&total.cpu_fft, st.cpu_fft},
                          {&total.seconds_gather, st.seconds_gather},
                          {&total.cpu_gather, st.cpu_gather},
                          {&total.seconds_history, st.seconds_history},
                          {&total.cpu_history, st.cpu_history},
                          {&total.seconds_gradnl, st.seconds_gradnl},
                          {&total.cpu_gradnl, st.cpu_gradnl}})
    *sum += add;
}

// The plan's parts one by one (the slab follows each plan's G and reaches the object).
std::vector<KSpace> execute_parts(const EnginePlan& e, EngineStats* stats) {
  const EngineOptions& o = e.state->options;
  if (o.hooks.progress)
    o.hooks.progress("engine: the slab follows each plan's G and reaches the object: " +
                     std::to_string(e.parts.size()) + " plans simulated one by one");
  std::vector<KSpace> out;
  EngineStats total;
  for (size_t j = 0; j < e.parts.size(); ++j) {
    EngineStats st;
    out.push_back(std::move(execute(e.parts[j], &st).front()));
    if (j == 0)
      total = st;
    else
      add_stats(total, st);
  }
  if (stats) *stats = total;
  return out;
}

}  // namespace

std::vector<KSpace> execute(const EnginePlan& e, EngineStats* stats) {
  if (!e.state) throw internal_error("engine: execute of an empty EnginePlan");
  if (!e.parts.empty()) return execute_parts(e, stats);
  const detail::PlanState& state = *e.state;
  const EngineOptions& o = state.options;
  const detail::SimFrame& frame = *state.frame;
  const phantoms::ScannerGeometry& scanner = *state.scanner;
  const phantoms::Phantom& phantom = frame.phantom();
  const ScanPlan& plan = *frame.plans().front();
  const Protocol& p = plan.protocol;
  auto say = [&](const std::string& s) {
    if (o.hooks.progress) o.hooks.progress(s);
  };
  EngineStats st;
  const int channels = e.channels;
  std::unique_ptr<Stage> raster = std::make_unique<Stage>(st.seconds_raster, st.cpu_raster);
  const phantoms::Grid3& grid = e.grid;
  // A moved phantom (baked, or the first pose's frame) is this scan's own: not worth a key, and it
  // must not evict the entry the object-frame scans around it share.
  const ScanObject scan =
      scan_object(plan, phantom, scanner, o, grid, channels, !frame.baked() && !frame.first_pose());
  const VoxelPhysics& physics = scan.physics;
  st.object_reused = scan.reused;
  const PoseFrame ref = physics.frame(plan.lines.front().pose, plan.lines.front().G);
  raster.reset();
  const Segments seg = detail::make_segments(p, e.segments);
  detail::TimeNodes nodes = state.nodes;
  std::unique_ptr<detail::SpinHistory> history;
  std::unique_ptr<detail::TimeNodes> deviation;
  if (e.history && e.history_split) {
    Stage s(st.seconds_history, st.cpu_history);
    // Every line's deviation is kept on at most ~4096 voxels (every stride-th active one).
    const int stride = std::max(1, int(physics.object().active.size() / 4096));
    detail::SpinHistory placement(physics, phantom, p, 1, stride);
    detail::TimeNodes dev = detail::deviation_nodes(
        plan, nodes, placement, physics, o.accuracy.history_tolerance, &st.history_max_deviation);
    // Only when that is fewer nodes than the path without reuse needs (with its history nodes,
    // at least as many as its pose nodes).
    if (size_t(detail::weight_sets(nodes)) + dev.lines.size() < state.plain.lines.size()) {
      deviation = std::make_unique<detail::TimeNodes>(std::move(dev));
      history = std::make_unique<detail::SpinHistory>(physics, phantom, p, o.resources.threads);
      st.history_nodes = int(deviation->lines.size());
      st.history_split = true;
    } else {
      nodes = state.plain;
    }
  }
  if (e.history && !deviation) {
    Stage s(st.seconds_history, st.cpu_history);
    // Placement follows at most ~200 000 voxels (every stride-th active one): the deviation's
    // maximum and decay over a sample of the object; the engine's own pass follows every voxel.
    const int stride = std::max(1, int(physics.object().active.size() / 200000));
    detail::SpinHistory placement(physics, phantom, p, o.resources.threads, stride);
    const size_t pose_nodes = nodes.lines.size();
    nodes = detail::add_history_nodes(plan, nodes, placement, physics, o.accuracy.history_tolerance,
                                      &st.history_max_deviation);
    history = std::make_unique<detail::SpinHistory>(physics, phantom, p, o.resources.threads);
    st.history_nodes = int(nodes.lines.size() - pose_nodes);
  }
  const int sets = detail::weight_sets(nodes);
  const int units = sets + (deviation ? int(deviation->lines.size()) : 0);
  const bool separable = e.separable;
  const ChunkLayout& lay = e.chunks;
  const std::vector<Chunk> chunks = detail::chunks_of(lay, channels, int(seg.t_s.size()));
  Nufft3 nufft(grid.n, lay.bases(), o.accuracy.kernel_width, o.accuracy.sigma, o.resources.threads,
               !separable, o.accuracy.fft_table.get());
  std::unique_ptr<detail::SeparableNode> sep;
  if (separable)
    sep = std::make_unique<detail::SeparableNode>(nufft, channels, seg, o.resources.grid_memory_gib,
                                                  o.resources.threads);
  const std::string layout = separable ? "separable (every readout along the object's x axis)"
                                       : "in " + std::to_string(lay.n_chunks()) + " chunk(s) of " +
                                             std::to_string(lay.coils_per_chunk) + " x " +
                                             std::to_string(lay.segments_per_chunk) + ", " +
                                             std::to_string(nufft.bytes() >> 20) + " MiB";
  say("engine: fine grid " + grid_text(grid.n) + " (oversampled " + grid_text(nufft.oversampled()) +
      (o.accuracy.fft_table ? ", lengths by " + o.accuracy.fft_table->source() : "") + "), " +
      std::to_string(units) + " time node(s), " + std::to_string(channels) + " channel(s) x " +
      std::to_string(seg.t_s.size()) + " segment(s) " + layout +
      (e.n_plans > 1 ? ", shared by " + std::to_string(e.n_plans) + " plans" : "") +
      (frame.baked() ? ", static pose baked into the phantom (object frame: " +
                           grid_text(frame.object_frame_need().n) + ")"
       : frame.first_pose() ? ", in the first pose's frame (object frame: " +
                                  grid_text(frame.object_frame_need().n) + ")"
                            : ""));

  std::vector<KSpace> out(size_t(e.n_plans),
                          KSpace{p.n_lines(), channels, p.n_readout(), {}, 0, 0});
  std::vector<Target> targets;
  for (size_t j = 0; j < out.size(); ++j) {
    out[j].data.assign(size_t(p.n_lines()) * size_t(channels) * size_t(p.n_readout()), {});
    targets.push_back({frame.plans()[j], &out[j]});
  }
  std::unique_ptr<detail::GradnlWarp> gradnl;
  if (o.physics.effects.gradnl && scanner.gradnl_strength != 0)
    gradnl =
        std::make_unique<detail::GradnlWarp>(physics, phantom, scanner, p, o.resources.threads);
  NodeRun run{targets, physics,      o,         seg,          chunks, nufft, st,
              nodes,   gradnl.get(), sep.get(), history.get()};
  run.done_after = detail::lines_done_after(nodes, int(plan.lines.size()));
  if (deviation) {
    run.deviation = deviation.get();
    // Every line takes a share of the deviation's nodes, which come after the weight sets.
    if (!deviation->lines.empty()) std::fill(run.done_after.begin(), run.done_after.end(), 0);
  }
  // A cancel is seen after the first block of lines, never before: a cancelled scan still returns
  // the lines it had time for, and at least one block of them.
  for (int u = 0; u < units && (u == 0 || !run.cancelled()); ++u) {
    if (u < sets)
      run.node(u);
    else
      run.deviation_node(size_t(u - sets));
    if (units > 1)
      say("engine: node " + std::to_string(u + 1) + "/" + std::to_string(units) +
          ", lines complete " + std::to_string(run.n_lines_complete()));
  }
  const double noise_sd =
      o.physics.effects.noise
          ? noise_sd_for_snr(p, detail::mean_flesh_signal(physics, phantom, ref), o.physics.snr)
          : 0;
  for (KSpace& ks : out) finish_kspace(ks, o, noise_sd);
  st.n_nodes = units;
  st.n_bases = channels * int(seg.t_s.size());
  st.n_chunks = separable ? 1 : lay.n_chunks();
  st.separable = separable;
  st.segments = int(seg.t_s.size());
  st.fine_n = grid.n;
  st.oversampled_n = nufft.oversampled();
  st.fine_spacing_mm = grid.spacing_mm;
  st.pose_baked = frame.baked();
  st.first_pose_frame = frame.first_pose();
  say(stage_text(st));
  if (stats) *stats = st;
  return out;
}

KSpace simulate(const ScanPlan& plan, const phantoms::Phantom& phantom,
                const phantoms::ScannerGeometry& scanner, const EngineOptions& o,
                EngineStats* stats) {
  return std::move(simulate_shared({&plan}, phantom, scanner, o, stats).front());
}

std::vector<KSpace> simulate_shared(const std::vector<const ScanPlan*>& plans,
                                    const phantoms::Phantom& phantom,
                                    const phantoms::ScannerGeometry& scanner,
                                    const EngineOptions& o, EngineStats* stats) {
  return execute(make_engine_plan(plans, phantom, scanner, o), stats);
}

}  // namespace pmc::seqsim
