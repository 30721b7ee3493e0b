#pragma once
// Bloch-lite k-space engine (docs/engine.md). Per line ℓ (pose A,d about c, gradient rotation G),
// coil c and readout sample n at time t_n:
//   k_S = G·P·k_L(n),  k_O = Aᵀ·k_S,
//   s = e^{−i2π k_S·((I−A)c + d)} · Σ_v w_c(x_v; pose, t_n) e^{−i2π k_O·x_v} h³ / Π sinc(k_O,i h_i)
// with the object on a FINE object-frame grid x_v (never the recon grid) and w the effect weights.
// Production evaluates the sum with a type-2 NUFFT; the rigid motion is exact per line; the
// scanner-frame weights are evaluated at time nodes and interpolated between them by pose;
// the phase along the readout is time-segmented (linear interpolation between segment times).
#include <atomic>
#include <complex>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "pmc/phantoms/grid.hpp"
#include "pmc/phantoms/phantom.hpp"
#include "pmc/phantoms/scanner.hpp"
#include "pmc/seqsim/scan_plan.hpp"

namespace pmc::seqsim {

class ObjectCache;  // object_cache.hpp
class FftTable;     // fft_table.hpp

// What an effect's voxel factor depends on besides the voxel (docs/adding-an-effect.md): the
// voxel's scanner position (the pose), the time within the readout, its excitation history (the TR
// index), the gradient frame G the sequence applied.
enum Depends : unsigned {
  kDependsPose = 1u << 0,
  kDependsReadoutTime = 1u << 1,
  kDependsHistory = 1u << 2,
  kDependsGradientFrame = 1u << 3,
};

struct Effects {
  bool coils = false, b0 = false, b1 = false, slab = false, noise = false, t2star = false,
       gradnl = false, spinhistory = false;
  // One switch per effect unit (seqsim/src/effect_units.hpp: each unit's word, default, Depends
  // and factor).
  static Effects all();  // everything but the opt-in gradnl
  static Effects none();
  // "all" | "none" | comma list of the units' words (names()); "all,gradnl" adds an opt-in one.
  // Throws pmc::Error.
  static Effects parse(const std::string& spec);
  std::string str() const;
  static std::string names();  // every unit's word, comma separated, in order
  // The union of the active units' Depends.
  unsigned depends() const;
  bool pose_dependent() const { return (depends() & kDependsPose) != 0; }
};

// How a line between two time nodes shares them (docs/engine.md, Time nodes): by its pose projected
// onto the segment between the nodes' poses (default), or by its time fraction (the earlier rule).
enum class NodeInterpolation { pose, time };

// What is simulated: the effects, the receive channels and the receiver noise. Its serialiser (the
// reuse fingerprint, cli/experiments/scan_runner.cpp) hashes all but the noise draw's seeds.
struct EnginePhysics {
  Effects effects = Effects::all();
  int n_coils = 8;         // receive channels when effects.coils (else one ideal channel)
  double snr = 40;         // mean flesh signal / noise SD of the stationary combined image
  std::uint64_t seed = 1;  // the receiver noise's seed unless noise_seed is set
  // The receiver noise's own seed (docs/engine.md, "Noise stage"); unset: seed. Nothing before the
  // noise stage reads it, so scans that differ only in it compute the same noiseless k-space.
  std::optional<std::uint64_t> noise_seed;
};

// How finely: discretisation and numerics (fine grid, raster, NUFFT kernel, readout segments, time
// nodes, coil table, the frame and path rules). Every field changes the k-space at the accuracy
// level (docs/engine.md, Accuracy): the fingerprint hashes all of them.
struct EngineAccuracy {
  int supersample = 3;          // partial-volume sub-samples per axis of the fine raster
  double grid_factor = 2.2;     // fine spacing h_a ≤ 1/(grid_factor · max |k_O,a|)
  double max_spacing_mm = 2.0;  // and never coarser than this (B0 dephasing lives on this grid)
  double margin_mm = 6;         // around the phantom's bounds
  int kernel_width = 7;         // ES kernel taps per axis (W = 6 reaches only ~1.3e-5)
  // Grid oversampling. σ = 1.75 (W = 7: 2.9e-6 against the exact DTFT, σ = 2: 1.3e-6) was measured
  // 10–15 % cheaper, but FFTW then rounds a chunk of 1 basis differently from a chunk of several,
  // so the k-space would depend on the memory budget's chunk layout (docs/engine.md).
  double sigma = 2.0;
  // FFTW's speed per length (fft_table.hpp, read by FftTable::read from bench_fft_sizes' file): the
  // oversampled lengths are then chosen for speed on the machine that measured it. Null (default):
  // the rule, the next even 2,3,5-smooth length, the same on every machine.
  std::shared_ptr<const FftTable> fft_table;
  int readout_segments =
      4;  // time segments along the readout when b0 or t2star is on (3.8e-3 vs exact)
  // Time nodes (docs/engine.md): neighbouring nodes at most the spacing apart, and every line
  // between them within the tolerance of the pose interpolated between them.
  double node_rotation_deg =
      3.0;  // coils vs exact, 0→8° sweep: 4.8e-4 at 2°, 4.9e-4 at 3°, 6.5e-4 at 4°, 2.8e-3 at 8°
  double node_translation_mm = 1.2;
  double node_tolerance_deg = 0.1;  // 3-axis tremor: 6.4e-4 at 0.1°, 9.5e-4 at 0.2°, 1.3e-3 at 0.4°
  double node_tolerance_mm = 0.04;
  NodeInterpolation node_interpolation = NodeInterpolation::pose;
  // Nodes reused across time (docs/engine.md, "Time nodes"): a segment may end at an earlier
  // node's pose when the lines between hold within the tolerance, so a motion that revisits poses
  // pays for the poses it covers, not for its path. Pose interpolation only. With spin history
  // (its factor depends on the path) only when reuse gains, the history's deviation from the steady
  // state then on time nodes of its own (EnginePlan::history_split).
  bool node_reuse = true;
  // Spin history (docs/engine.md): nodes in the stretches held at one pose, so that the factor of
  // every voxel interpolated in time between them misses by at most this fraction of the voxel's
  // nominal steady-state signal (through-slab scan against per-TR direct summation, normwise:
  // 0.84–2.6 × the tolerance, tests/seqsim/spin_history_test.cpp).
  double history_tolerance = 3e-4;
  double coil_table_mm = 4.0;  // receive fields tabulated at this spacing (0 = exact per voxel)
  // Static pose baked into the phantom (docs/engine.md): when every line of every plan has the same
  // pose (A, d) and rotation centre c, bitwise, simulate the phantom moved rigidly into that pose,
  // phantoms::transformed(phantom, A, (I − A)c + d), at the identity pose — the same physics — if
  // its fine grid has fewer voxels than the object frame's (a scan held at a rotated pose under G =
  // I: its k is axis-aligned in the scanner frame, not in the object's). Never for a moving plan,
  // nor when baking gains nothing (G = A, identity pose). EnginePlan::baked tells which. Off by
  // default: a still scan compared with moving ones (truth- or tracker-corrected: their k_O is the
  // still scan's) must share their frame and grid, or the comparison carries the raster's grid
  // dependence (1e-2, tests/loop/closed_loop_test.cpp); reproduce turns it on for Fig 8's finals.
  bool bake_static_pose = false;
  // When every line of every plan reads k_O along the object's x axis (scans corrected with the
  // true pose from an identity first pose; still scans at the identity without correction):
  // transform axis by axis, each axis's kernel taps right after its FFT, no oversampled grid
  // (docs/engine.md, Separable path). The same NUFFT to float rounding; false: the general 3D path
  // (for comparison).
  bool separable_lines = true;
  // The first pose's frame (docs/engine.md, "The first pose's frame"): when every plan's first line
  // has one rotation R0 other than the identity (bitwise) and one rotation centre, simulate the
  // phantom rotated about the centre by R0 with every line's rotation A·R0ᵀ — the same physics — so
  // that the grid is the object's at its first pose: a scan corrected with the true pose from R0
  // (G = A(t)·A(t₀)ᵀ, k_O = R0ᵀ·k_L) then reads k along x and takes the separable path, and every
  // scan starting at R0 (still, corrected, uncorrected) is in the same frame. Not when
  // bake_static_pose bakes the pose, nor when every readout runs along the object's x axis and
  // would not in that frame (G = A), nor when fine_grid is given (it is in the object frame:
  // scans compared on a common grid stay there). EnginePlan::first_pose_frame tells which. false:
  // the object frame (for comparison).
  bool first_pose_frame = true;
  // The fine grid to simulate on, instead of the one the plan's k extent chooses, IN THE FRAME THE
  // bake rule above picks for the plans simulated (the moved phantom's frame = the scanner frame
  // when baked, else the object frame: never the first pose's); common_grid() of the same plans
  // and options gives a grid in that same frame. Scans that are compared with each other
  // (stationary / corrected / uncorrected) must share one: the B0 model depends on the fine grid
  // (docs/reproduce.md) — and hence one frame (set bake_static_pose the same way for all of
  // them; a scan given a grid is never in the first pose's frame). It must be at least as
  // fine and as large as the grid the plan needs (EnginePlan::grid), else simulate() throws.
  std::optional<phantoms::Grid3> fine_grid;
};

// What the run may use: threads, memory, the raster cache. None changes a bit of the k-space
// (static partitions; chunk layouts give the same bits, docs/engine.md "Chunks"; the cache is
// bit-identical): not in the fingerprint.
struct EngineResources {
  int threads = 2;
  double grid_memory_gib =
      2.75;  // budget for one chunk of interleaved oversampled grids (chunk_layout)
  // Opt-in reuse of the raster stage (fine object + coil table) by later scans whose inputs equal
  // an earlier one's (object_cache.hpp; bit-identical k-space). Null: every scan builds its own.
  // Scans with a baked static pose neither use nor replace the cached entry.
  std::shared_ptr<ObjectCache> object_cache;
};

// How the result is handed back and watched: deferred noise, progress, cancel, lines done. Not in
// the fingerprint.
struct EngineHooks {
  // true: return the noiseless k-space, with KSpace::noise_sd set to the SD the noise stage would
  // add; add_receiver_noise() then adds a draw of it (several draws of one simulation, each scan
  // its own). false: the engine adds the draw of noise_seed (or seed) itself.
  bool defer_noise = false;
  std::function<void(const std::string&)> progress;  // optional progress lines
  // Checked between nodes and between blocks of 256 lines within one: when set, simulate() stops
  // and returns the lines completed so far (KSpace::n_lines_complete, at least the first block).
  const std::atomic<bool>* cancel = nullptr;
  // Called whenever the number of leading lines that are final grows (nodes are in time order).
  std::function<void(int lines_complete)> lines_done;
};

// The engine's options in four groups (docs/engine.md, "Options"): physics and accuracy make the
// k-space, resources and hooks only run it.
struct EngineOptions {
  EnginePhysics physics;
  EngineAccuracy accuracy;
  EngineResources resources;
  EngineHooks hooks;
};

struct KSpace {
  int n_lines = 0, n_coils = 0, n_samples = 0;
  std::vector<std::complex<float>> data;  // [line][coil][sample] (ISMRMRD channel-major per line)
  double noise_sd = 0;       // per complex sample (E|n|² = noise_sd²); 0 without noise
  int n_lines_complete = 0;  // lines [0, n) are final (n_lines unless cancelled; the rest are zero)
  std::complex<float>* line(int l) {
    return data.data() + size_t(l) * size_t(n_coils) * size_t(n_samples);
  }
  const std::complex<float>* line(int l) const {
    return data.data() + size_t(l) * size_t(n_coils) * size_t(n_samples);
  }
};

struct EngineStats {
  int n_nodes = 0, n_bases = 0, n_chunks = 0, segments = 1;
  std::array<int, 3> fine_n{}, oversampled_n{};
  Eigen::Vector3d fine_spacing_mm = Eigen::Vector3d::Zero();
  double seconds_raster = 0, seconds_fill = 0, seconds_fft = 0, seconds_gather = 0;  // wall
  double cpu_raster = 0, cpu_fill = 0, cpu_fft = 0,
         cpu_gather = 0;                        // process CPU seconds (all threads)
  double seconds_history = 0, cpu_history = 0;  // spin history: placing its nodes (one pass)
  int history_nodes = 0;                        // time nodes the spin history added to the pose's
  double history_max_deviation = 0;  // largest |factor − its steady state| at a node's pose node
  // The deviation from the steady state ran on nodes of its own beside reused weight sets
  // (EnginePlan::history_split, when that is fewer nodes than the path without reuse).
  bool history_split = false;
  double seconds_gradnl = 0,
         cpu_gradnl = 0;  // the per-node apparent object under gradient nonlinearity
  bool pose_baked =
      false;  // the static pose was baked into the phantom (EngineAccuracy::bake_static_pose)
  bool first_pose_frame = false;  // simulated in the first pose's frame (EngineAccuracy)
  bool object_reused =
      false;               // the fine object and coil table came from EngineResources::object_cache
  bool separable = false;  // the separable path ran (EngineAccuracy::separable_lines)
};

// How simulate() splits channels × readout segments into chunks of interleaved oversampled grids
// (each chunk is filled, transformed and gathered in turn at every time node) so that one chunk
// stays within options.grid_memory_gib: as many whole coils (all segments) as fit, at most 32; when
// not even one coil's segments fit, one coil's segments in equal consecutive groups of as many as
// fit (at least one). Both give the same k-space bit for bit (docs/engine.md, Chunks).
struct ChunkLayout {
  int coils_per_chunk = 1, segments_per_chunk = 1;
  int coil_chunks = 1, segment_chunks = 1;  // chunks = coil_chunks × segment_chunks
  int n_chunks() const { return coil_chunks * segment_chunks; }
  int bases() const { return coils_per_chunk * segments_per_chunk; }  // grids a chunk holds
};
ChunkLayout chunk_layout(const std::array<int, 3>& fine_n, const EngineOptions& options,
                         int channels, int segments);

namespace detail {
struct PlanState;  // engine_plan.cpp
}

// What simulate_shared will do for a set of plans, decided before anything expensive runs: make
// the plan, then execute it (as FINUFFT does; docs/engine.md, "The plan"). `reproduce --dry-run`
// and its cost model read it; simulate() and simulate_shared() are make_engine_plan + execute. The
// spin history places its own nodes on the fine object when the plan is executed (history), after
// the raster: node_lines are the pose's.
struct EnginePlan {
  int n_plans = 0, lines = 0, samples = 0;  // lines and readout samples per plan
  int channels = 1;  // n_coils with effects.coils (1..core::kMaxCoils), else one ideal channel
  int segments = 1;  // readout time segments: readout_segments with b0 or t2star, else 1
  // The fine grid, in the frame `baked` picks (EngineAccuracy::fine_grid if set, checked against
  // what the plans need; else the coarsest grid that resolves every plan's object-frame k and
  // holds the phantom, with gradnl its apparent displaced object). Scans compared with each other
  // take the grid of a plan of all of their plans (EngineAccuracy::fine_grid).
  phantoms::Grid3 grid;
  std::array<int, 3> object_frame_n{};  // what the object frame would need (= grid.n unless baked)
  std::array<int, 3> oversampled_n{};   // the NUFFT's grid (unused on the separable path)
  ChunkLayout chunks;
  bool baked = false;  // EngineAccuracy::bake_static_pose applies (one pose on every line)
  bool first_pose_frame = false;  // EngineAccuracy::first_pose_frame applies
  bool separable = false;         // every line of every plan reads k_O along the object's x axis
  bool slab_frame = false;  // the slab reaches the object: its frame joins the pose nodes follow
  // Plans whose G differ when an effect that depends on G reaches the object (the slab, and the
  // spin history through it): each is simulated alone on this plan's grid, by its own part.
  std::vector<EnginePlan> parts;
  std::vector<int> node_lines;  // the pose's time nodes (increasing, first and last line)
  // With node reuse (EngineAccuracy::node_reuse), per node the weight set it takes: nodes of one
  // set share one fill and FFT. Empty: one set per node.
  std::vector<int> node_sets;
  bool history = false;  // the spin history adds nodes when executed (EngineStats)
  // With node reuse and spin history, when reuse gains: the weight sets carry the steady state of
  // their flips and the history's deviation from it takes nodes of its own, in time order — if,
  // once they are placed (when executed), the sets and they are fewer than the nodes without
  // reuse; else the scan runs on those (EngineStats::history_split tells which). path_nodes: those
  // nodes' count, which nodes() then reports (the most the scan runs).
  bool history_split = false;
  int path_nodes = 0;
  // Per plan (of the first, for parts): line gathers (a line between two nodes is gathered from
  // each node whose share of it is not zero), of which readouts along the object's x axis; and Σ
  // over nodes of the distinct phase encodes of their lines (the separable path's y slots; over
  // every part).
  long gathered_lines = 0, gathered_along_x = 0, phase_slots = 0;
  int nodes() const;  // the pose's weight sets (one per node without reuse; path_nodes with
                      // history_split), summed over parts
  double fine_voxels() const { return double(grid.n[0]) * grid.n[1] * grid.n[2]; }
  double oversampled_points() const {
    return double(oversampled_n[0]) * oversampled_n[1] * oversampled_n[2];
  }
  double grid_gib() const {  // one chunk's grids: the engine's largest allocation
    return separable ? 0.0
                     : 8.0 * double(chunks.bases()) * oversampled_points() / double(1ull << 30);
  }
  // The plans, phantom and scanner it was made from (referenced: they must outlive it), the
  // frame, the nodes and a copy of the options.
  std::shared_ptr<const detail::PlanState> state;
};

// Throws pmc::Error: bad input for invalid options or a fine_grid that is too coarse or too small;
// an internal error when the plans differ in more than G (protocol, encoding or poses).
EnginePlan make_engine_plan(const std::vector<const ScanPlan*>& plans,
                            const phantoms::Phantom& phantom,
                            const phantoms::ScannerGeometry& scanner, const EngineOptions& options);
// One k-space per plan, in the plans' order.
std::vector<KSpace> execute(const EnginePlan& e, EngineStats* stats = nullptr);

// The fine grid of scans that are compared with each other (stationary / corrected / uncorrected:
// any poses), by the rule make_engine_plan applies to one plan: the grid that resolves every plan's
// object-frame k and holds the phantom, in the frame the plans pick together (baked: all of them
// hold one pose, bitwise, and bake_static_pose is on). Pass it to each scan as
// EngineAccuracy::fine_grid, with bake_static_pose set so that each scan alone picks the same
// frame. Throws pmc::Error as make_engine_plan.
struct CommonGrid {
  phantoms::Grid3 grid;
  bool baked = false;
};
CommonGrid common_grid(const std::vector<const ScanPlan*>& plans, const phantoms::Phantom& phantom,
                       const phantoms::ScannerGeometry& scanner, const EngineOptions& options);

// Steady-state spoiled-GRE signal of a tissue (PD · Ernst · e^{−TE/T2*}) at flip·b1_scale.
double steady_state_signal(const phantoms::Tissue& t, const Protocol& p, double b1_scale = 1.0);
std::vector<double> steady_state_values(const phantoms::Phantom& ph, const Protocol& p);

// Production path.
KSpace simulate(const ScanPlan& plan, const phantoms::Phantom& phantom,
                const phantoms::ScannerGeometry& scanner, const EngineOptions& options,
                EngineStats* stats = nullptr);

// Several plans of the same motion — identical protocol, encoding order and poses at the same echo
// times; only their gradient rotations G differ (e.g. a corrected and an uncorrected scan) — at the
// cost of one: every time node's fill and FFT serve all of them, each plan's lines are gathered at
// their own k. The fine grid covers every plan's k, so each result equals simulate() of that plan
// up to the raster of a (possibly) larger grid; the noise of each is that of simulate() with the
// same seed. Throws pmc::Error when the plans differ in more than G.
std::vector<KSpace> simulate_shared(const std::vector<const ScanPlan*>& plans,
                                    const phantoms::Phantom& phantom,
                                    const phantoms::ScannerGeometry& scanner,
                                    const EngineOptions& options, EngineStats* stats = nullptr);

// Analytic path: effects off, additive phantoms only: s = e^{−i2πk_S·((I−A)c+d)} ·
// FT[phantom](Aᵀk_S) with the steady-state tissue values. One channel.
KSpace simulate_analytic(const ScanPlan& plan, const phantoms::Phantom& phantom, int threads = 2);

// The noise stage: complex Gaussian noise of E|n|² = ks.noise_sd² added to the complete lines
// [0, n_lines_complete) from the counter-based generator of `noise_seed` — the same samples for a
// seed whatever the thread count. simulate() with noise_seed = s (defer_noise off) returns exactly
// simulate() with defer_noise on followed by add_receiver_noise(ks, s). No-op when noise_sd is 0.
void add_receiver_noise(KSpace& ks, std::uint64_t noise_seed);

// A scan's own noise seed from the run's seed and a stable name of the scan (its role, e.g.
// "fig9/mild/stationary"): splitmix64 of the seed and the role's FNV-1a. Different roles give
// independent draws; the same seed and role always the same one.
std::uint64_t noise_seed_for(std::uint64_t seed, const std::string& role);

// Noise SD per complex sample that gives `snr` for a mean combined flesh signal `mean_signal`
// (continuous-object units) under the unnormalised inverse DFT of the recon.
double noise_sd_for_snr(const Protocol& p, double mean_signal, double snr);

}  // namespace pmc::seqsim
