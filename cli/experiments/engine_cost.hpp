#pragma once
// A CPU-time estimate of the k-space engine's plan (seqsim::EnginePlan: fine grid, time nodes, coil
// chunks, made without the physics in milliseconds) from measured per-item costs, so that
// `reproduce --dry-run` can list every scan and its cost before anything expensive runs.
#include <array>
#include <string>

#include "pmc/phantoms/phantom.hpp"
#include "pmc/seqsim/engine.hpp"
#include "pmc/seqsim/scan_plan.hpp"

namespace pmc::experiments {

// The dry run reads the engine's own plan (seqsim::make_engine_plan): fine grid, frame, path,
// chunks, time nodes and gathers, as simulate_shared will execute it.
using seqsim::EnginePlan;

// CPU seconds (user + sys, all threads) per unit of work. Fitted to the stage times in scans.csv of
// a full `reproduce all` on 2 idle cores (1010 CPU-s in all; docs/performance.md, docs/reproduce.md
// "Cost model"): every fill + FFT and gather figure below is from that run.
struct CostModel {
  // Raster (ss³) + labels + dipole maps + coil table, per fine voxel, when the scan builds its
  // object (fig8 308×190×66: 8.6–9.5 CPU-s). A scan of the same grid group as an earlier one
  // reuses it (seqsim::ObjectCache): ScanRunner then counts 0.
  double raster_s_per_voxel = 2.3e-6;
  // fill + FFT per basis slot × oversampled point: a part per node (clear, fill, the passes over
  // the non-zero columns), and the rows the nodes' lines read, about the whole grid once per scan
  // whatever the node count (a moving node reads a narrow band). Fit: a fig8 still scan (1 node,
  // 32 slots × 625×384×135) 7.2 CPU-s, fig9-severe (50 nodes, 32 × 720×432×180) 121 CPU-s;
  // fig9-moderate / strong (29 nodes) 39 / 53 (model 48 / 54), fig8 corrected scans (3–9 nodes)
  // 8.4–19.4 (model 9.9–17.9).
  // Since the contiguous pass layout and the FFT lengths chosen for FFTW's speed, both are scaled
  // by 0.63, the measured fill + FFT of a full `reproduce all` (297 CPU-s) over the fitted
  // constants' estimate for the same scans (472; docs/performance.md); the gather constants are as
  // fitted.
  double fft_fill_s_per_point = 0.82e-9;
  double fft_rows_s_per_point = 3.5e-9;
  // Gather, per sample and coil group (one kernel gather serves the group's coils), a + b·coils:
  // fig8 still scans (4 groups of 2 coils) 12.1–13.1 CPU-s for 29.9 M sample-groups, fig9 (3 of 3)
  // 6.0 for 11.2 M, fig9-severe (8 of 1) 7.6 for 29.9 M (model 9.0).
  double gather_s_per_call = 1.8e-7;
  double gather_s_per_call_coil = 1.2e-7;
  // Readouts along the object's x axis ((y, z) taps contracted once per line): fig9 stationary,
  // 4.1 CPU-s for 11.2 M sample-groups against 7.8 per sample (docs/performance.md).
  double gather_along_x_factor = 0.53;
  // Page faults of the grid: its block is kept for the next scan (seqsim::release_grid_memory), so
  // only growth faults; 50 s of system time in the whole run.
  double first_touch_s_per_gib = 0.5;
  double recon_s_per_sample = 3.0e-8;  // SoS recon, per coil-sample
  // The separable path (fig9-moderate truth, 33 nodes, and fig9 still truth, 1 node,
  // both 304×189×59 and 8 coils × 4 segments, idle 2 cores): node weights per fine voxel and node
  // (3.65 CPU-s / 33 nodes); y and z passes per fine voxel × basis × node (the y FFTs) plus per y
  // slot × fine (x, z) column × basis (the y taps and the z pass): 6.3 and 3.4 CPU-s; x pass and
  // samples per gathered sample × channel: 1.0 and 0.6 CPU-s.
  double sep_weights_s_per_voxel = 3.3e-8;
  double sep_y_s_per_point = 4.0e-10;
  double sep_slot_s_per_column = 2.6e-8;
  double sep_x_s_per_sample = 2.5e-8;
  // Spin history (seqsim/src/spin_history.hpp), fitted to two runs of fig9-moderate uncorrected
  // (325×197×64 fine voxels, 45 nodes with it, 33 without; docs/performance.md): the pass that
  // places its nodes, per fine voxel (2.40 and 2.56 CPU-s), and the history's advance and factors
  // per fine voxel and node (the fill stage's CPU beyond 45 nodes at the per-node fill of the run
  // without it: 7.3 and 9.1 CPU-s). The nodes it adds are placed on the rasterised object, so a
  // plan does not know them: their fill + FFT is not counted.
  double history_place_s_per_voxel = 6.0e-7;
  double history_s_per_voxel_node = 4.4e-8;
};

struct CostEstimate {
  double raster_s = 0, per_node_s = 0, fft_fill_s = 0, gather_s = 0, other_s = 0;
  double history_s = 0;  // the spin history's pass (EnginePlan::history), without its own nodes
  double total_s() const { return raster_s + fft_fill_s + gather_s + other_s + history_s; }
};

// The first plan's cost, with every plan's fill + FFT (each scan counts its own gather:
// ScanRunner). A plan of parts (plans whose G the slab follows, simulated one by one): every part's
// fill + FFT, one raster (ScanRunner's object cache serves the later parts).
CostEstimate estimate_cost(const EnginePlan& p, const CostModel& m = {});

std::string grid_text(const std::array<int, 3>& n);

}  // namespace pmc::experiments
