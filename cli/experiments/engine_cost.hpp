#pragma once
// What the k-space engine will do for a scan plan — fine grid, time nodes, coil chunks — computed
// without the physics (milliseconds), and a CPU-time estimate from measured per-item costs, so that
// `reproduce --dry-run` can list every scan and its cost before anything expensive runs.
#include <array>
#include <string>

#include "pmc/phantoms/phantom.hpp"
#include "pmc/seqsim/engine.hpp"
#include "pmc/seqsim/scan_plan.hpp"

namespace pmc::experiments {

struct EnginePlan {
  int lines = 0, samples = 0, channels = 0, segments = 1;
  int nodes = 1;           // time nodes (docs/engine.md): each repeats fill + FFT of every chunk
  int per_chunk = 1, n_chunks = 1;  // coils per chunk; chunks in all (coil groups × segment groups)
  int segments_per_chunk = 1;        // = segments unless one coil's segments exceed the memory budget
  std::array<int, 3> fine_n{}, oversampled_n{};
  bool pose_baked = false;  // the static pose baked into the phantom (seqsim::bakes_static_pose)
  double fine_voxels() const { return double(fine_n[0]) * fine_n[1] * fine_n[2]; }
  double oversampled_points() const { return double(oversampled_n[0]) * oversampled_n[1] * oversampled_n[2]; }
  double grid_gib() const {  // one chunk's grids: the engine's largest allocation
    return 8.0 * double(per_chunk) * segments_per_chunk * oversampled_points() / double(1ull << 30);
  }
  // Gathered line-passes: a line between two nodes is gathered from both, unless it sits at one
  // node's pose (seqsim::time_node_summary). -1: not known, counted as if every line needed both.
  long gathered = -1;
  long gathered_along_x = 0;  // of those, readouts along the object's x axis (cheaper per sample)
  double gathered_lines() const {
    return gathered >= 0 ? double(gathered) : nodes > 1 ? 2.0 * lines - nodes : double(lines);
  }
};

// The engine's own choices (same functions and rules as seqsim::simulate). grid_plan: the plan whose
// k extent sets the fine grid, if not `plan` (simulate_shared: every shared plan's lines); o.fine_grid
// (a common grid) overrides both, as in the engine.
EnginePlan plan_engine(const seqsim::ScanPlan& plan, const phantoms::Phantom& phantom,
                       const phantoms::ScannerGeometry& scanner, const seqsim::EngineOptions& o,
                       const seqsim::ScanPlan* grid_plan = nullptr);

// CPU seconds (user + sys, all threads) per unit of work. Defaults: fitted to the engine's stage
// times of full-size fig9-mild scans (stationary: 1 node, corrected/uncorrected: 10 nodes) with the
// pose-rule nodes and per-node pruned FFT, 2026-12-12 15:42–15:49 at load averages 6–11
// (docs/reproduce.md, "Cost model"). A node's FFT only transforms the rows its lines read, so its
// fill + FFT has a fixed part and a part that grows with the lines it serves.
struct CostModel {
  double raster_s_per_voxel = 1.5e-6;          // raster (ss³) + labels + coil table, per fine voxel
  // fill + FFT per node, per basis slot × oversampled point: a fixed part, and the part of the
  // pruned FFT that grows with the rows the node's lines read, whole (every row) from about
  // `fft_full_lines` gathered lines on. 2026-12-12 21:37 at load ≈ 1.7:
  // `MAX_NODES=6 bash bench/seqsim_fig9.sh fig9 fig9-severe none` 3.06 CPU-s a node (32 slots ×
  // 720×432×180, ≈ 146 lines a node); a fig8 still scan (1 node, 14592 lines) 10.6 CPU-s for 32
  // slots × 625×384×135.
  double fft_fill_s_per_point = 1.4e-9;
  double fft_rows_s_per_point = 8.8e-9;
  double fft_full_lines = 4100;
  // Gather, per sample and coil group (one kernel gather serves the group's coils), a + b·coils:
  // 2026-12-12 21:05 at load ≈ 5, fig8 (4 groups of 2 coils) and fig9 (3 of 3) scans of a still
  // object tilted 0.05°, 8 coils, all effects: 15.8 CPU-s for 29.9 M sample-groups and 7.8 for 11.2 M
  // (0.53 / 0.70 µs; bench_seqsim BM_GatherInOrder: 1 coil ≈ 0.8 of 2).
  double gather_s_per_call = 3.5e-7;
  double gather_s_per_call_coil = 1.2e-7;
  // Readouts along the object's x axis ((y, z) taps contracted once per line): fig9 stationary,
  // same run conditions, 4.1 CPU-s for 11.2 M sample-groups against 7.8 per sample.
  double gather_along_x_factor = 0.53;
  double first_touch_s_per_gib = 2.0;          // page faults of the grid, once per scan
  double recon_s_per_sample = 3.0e-8;          // SoS recon, per coil-sample
};

struct CostEstimate {
  double raster_s = 0, per_node_s = 0, fft_fill_s = 0, gather_s = 0, other_s = 0;
  double total_s() const { return raster_s + fft_fill_s + gather_s + other_s; }
};

CostEstimate estimate_cost(const EnginePlan& p, const CostModel& m = {});

std::string grid_text(const std::array<int, 3>& n);

}  // namespace pmc::experiments
