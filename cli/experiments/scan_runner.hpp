#pragma once
// The scans of a reproduce run, planned up front: every TR loop is run first (cheap), the engine's
// plan and a CPU estimate are computed for each (engine_cost.hpp), and scans whose plans are
// identical — same poses, gradient rotations, engine options, seed and scanner; not the noise,
// which each scan draws itself — are simulated once and their noiseless k-space reused (e.g. Fig
// 9's stationary scan is the same at every level), and scans of the same motion that differ only in
// their gradient rotations (Fig 9's corrected and uncorrected scans) share the engine's time nodes:
// one fill + FFT per node serves both. The same list drives `--dry-run`, the progress units and
// DIR/scans.csv (planned vs measured cost per scan).
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "engine_cost.hpp"
#include "experiment.hpp"

namespace pmc::experiments {

struct PlannedScan {
  std::string label;  // e.g. "fig8 test0 initial", "fig9 mild stationary"
  ScanSpec spec;
  // Scans with the same non-empty group are simulated on one common fine grid (the finest any of
  // them needs): the images they are compared with each other by then differ by the physics only,
  // not by the B0 model's dependence on the fine grid (docs/reproduce.md, "One fine grid").
  std::string grid_group = {};
};

struct ScanRecord {
  std::string label;
  EnginePlan engine;
  CostEstimate estimate;
  std::uint64_t fingerprint = 0;
  int reuse_of = -1;  // index of the identical earlier scan, or -1
  int shares_with =
      -1;  // index of the earlier scan of the same poses whose engine run computes this one, or -1
  std::vector<int> companions;  // the later scans this one's engine run computes too
  double tr_loop_cpu_s = 0, physics_cpu_s = 0, physics_wall_s = 0;
  seqsim::EngineStats stats;
  bool done = false;
};

class ScanRunner {
 public:
  // Runs every TR loop and plans the engine for each scan (no physics).
  void prepare(std::vector<PlannedScan> scans, const phantoms::Phantom& phantom);
  // The scan's result with its image: simulated, or the identical earlier scan's noiseless k-space
  // with this scan's own noise draw (ScanSpec::noise_role) added and reconstructed. Each label
  // once. `lines_done(fraction)` is called as the engine finishes lines (progress within a long
  // scan).
  ScanResult run(const std::string& label, const phantoms::Phantom& phantom,
                 const std::function<void(double)>& lines_done = {});

  const std::vector<ScanRecord>& records() const { return records_; }
  double units(
      const std::string& label) const;  // progress units: the scan's estimated CPU s (1 if reused)
  double estimated_cpu_s() const;       // physics of the scans that are not reused
  double mean_tr_loop_cpu_s(const std::string& label_prefix) const;
  std::string plan_table() const;  // the dry run's listing (markdown)
  std::string csv() const;         // DIR/scans.csv

 private:
  int index_of(const std::string& label) const;
  std::vector<PlannedScan> scans_;
  std::vector<ScanResult> results_;  // TR-loop halves, consumed by run()
  std::vector<ScanRecord> records_;
  // The engine's k-space (noiseless with a noise role) of scans that a later scan reuses, until the
  // last of them has run: each reuse adds its own noise draw.
  std::vector<seqsim::KSpace> kept_;
  bool reused_later(int i) const;  // a scan not yet run reuses scan i
  // The engine's raster stage, shared by this run's scans on one grid (seqsim/object_cache.hpp).
  std::shared_ptr<seqsim::ObjectCache> object_cache_;
  void share(int lead_scan, int companion, const phantoms::Phantom& phantom);
  void assign_common_grids(const phantoms::Phantom& phantom);
  void run_engine(int i, ScanResult& r, const phantoms::Phantom& phantom,
                  const std::function<void(double)>& lines_done);
};

// Identity of what the engine would compute from r's plan (FNV-1a of every input it reads before
// the noise stage: neither ScanSpec::noise_role nor EnginePhysics::noise_seed is in it).
// with_gradients = false: what scans sharing their time nodes must have in common (all but G).
std::uint64_t physics_fingerprint(const ScanResult& r, const ScanSpec& spec,
                                  bool with_gradients = true);

double process_cpu_s();

}  // namespace pmc::experiments
