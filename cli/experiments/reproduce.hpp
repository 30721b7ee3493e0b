#pragma once
// `pmcsim reproduce`: the paper's Fig 8, Table I, Fig 9 and the ablation, with ground truth.
#include <chrono>
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "experiment.hpp"
#include "idle_worker.hpp"
#include "scan_runner.hpp"

namespace pmc::experiments {

struct ReproduceOptions {
  std::string what = "all";  // fig8 | table1 | fig9 | all
  bool quick = false;
  std::string out_dir = "results";
  std::uint64_t seed = 1;
  int threads = 2;
  std::string python = "/usr/bin/python3";
  std::string scripts_dir;  // where plots.py and make_report.py live
  std::string paper_dir;    // docs/paper of the project
  bool dry_run = false;     // list the scans, their engine plans and estimated cost; no physics
  // Engine overrides for error-budget studies (docs/reproduce.md); unset: the reproduce defaults.
  std::optional<std::string> effects;
  std::optional<int> coils;
  std::optional<double> node_spacing_deg, node_tolerance_deg;
  std::optional<int> readout_segments;
  std::vector<std::string> fig9_levels{"mild", "moderate", "strong",
                                       "severe"};  // --levels (studies)
  std::vector<int> fig8_tests{0, 1, 2, 3, 4};      // --tests (studies)
  // The measured loop's real-time TRs (--loop-trs); unset: 7296 (the fig9 scan), 1024 with --quick.
  std::optional<int> loop_trs;
  // The virtual clock's query delays (--query-delays FILE); null: the recorded distribution.
  loop::DelaySamples query_delays;
  // --frame FRAME.txt: X applied to every tracker-corrected scan (docs/frame-calibration.md).
  std::optional<Eigen::Quaterniond> frame;
};

// Stage, percent and time left on stderr; work is counted in arbitrary units planned up front.
class Progress {
 public:
  explicit Progress(double total_units);
  void step(const std::string& stage, double units);
  // Within a long stage: `units` of it done so far (printed at most every 10 s).
  void partial(const std::string& stage, double units);
  double elapsed_s() const;

 private:
  void print(const std::string& stage, double done) const;
  mutable std::mutex mu_;  // the idle worker's tasks report too
  double total_, done_ = 0, last_partial_s_ = 0;
  std::chrono::steady_clock::time_point start_;
};

// Progress units (≈ CPU s) of one Fig 8 test's two registrations (docs/registration.md: ≈ 3 CPU-s
// per rigid registration at fig9 size; fig8 volumes are twice as large).
constexpr double kRegistrationUnits = 10.0;
// The ablation's TR loops (device emulation + tracker, no physics; the planner measures one).
constexpr int kAblationJobs = 21 * 5;  // 20 imperfections alone + all, × 5 tests
// The compliance sweep's TR loops (compliance_sweep.csv): 4 scales of the fraction × 5 tests.
constexpr int kComplianceSweepJobs = 4 * 5;

struct Context {
  ReproduceOptions opt;
  phantoms::Phantom phantom;
  Progress* progress = nullptr;
  ScanRunner* scans = nullptr;
  // Post-processing of finished scans (registrations, comparisons, panels, plots, NIfTI writes) and
  // the ablation run here, at idle priority, overlapping the next scans; null: in line. Experiments
  // wait for it before they write what their tasks computed.
  IdleWorker* worker = nullptr;
  double ablation_job_units = 0.1;  // ≈ CPU s of one ablation TR loop (measured while planning)
  std::map<std::string, std::string> summary;  // -> summary.csv (report's "measured" column)
  std::vector<std::string> written;            // files written, for the final summary
};

seqsim::Protocol fig8_protocol(const ReproduceOptions& o);
seqsim::Protocol fig9_protocol(const ReproduceOptions& o);
ScanSpec base_spec(const Context& ctx, const seqsim::Protocol& p,
                   const phantoms::Trajectory& motion, Correction c);

// Time nodes reproduce uses (docs/reproduce.md, error budgets); node translations scale with the
// rotations at 0.4 mm per degree.
struct NodeSetting {
  double spacing_deg, tolerance_deg;
};
inline constexpr NodeSetting kNodes{4.0, 0.4};         // Fig 8, Fig 9 mild and moderate
inline constexpr NodeSetting kCoarseNodes{12.0, 2.0};  // Fig 9 strong and severe
void set_nodes(seqsim::EngineOptions& e, NodeSetting n);

// Noise floors (docs/reproduce.md, "Noise"): each reference scan (Fig 9's stationary, Fig 8's
// initial) draws this many more noise realisations of its noiseless k-space.
inline constexpr int kNoiseRepeats = 5;
// The object mask every Fig 8 / Fig 9 comparison uses: the reference's noiseless image above 10 %
// of its maximum (recon::object_mask); the noisy image's when there is no noiseless one.
std::vector<unsigned char> comparison_mask(const ScanResult& reference);
struct MaskedMetrics {
  double nrmse = 0, ssim = 0;
};
// NRMSE and SSIM of a against ref over the mask (recon::nrmse, recon::ssim).
MaskedMetrics compare_masked(const recon::Image3& a, const recon::Image3& ref,
                             const std::vector<unsigned char>& mask);
// Mean and sample SD over the reference's noise repeats of their NRMSE and SSIM against the
// reference image: two scans that differ only in their noise.
struct NoiseFloor {
  double nrmse = 0, nrmse_sd = 0, ssim = 0, ssim_sd = 0;
  int draws = 0;
};
NoiseFloor noise_floor(const ScanResult& reference, const std::vector<unsigned char>& mask);

// The scans each experiment makes, in the order it makes them (labels as in scans.csv).
std::vector<PlannedScan> fig8_scans(const Context& ctx);  // test<k> {initial, corrected, final}
std::vector<PlannedScan> fig9_scans(
    const Context& ctx);  // <level> {stationary, corrected, uncorrected}
phantoms::Trajectory fig8_motion(const Context& ctx, const seqsim::Protocol& p, int test);
phantoms::Trajectory fig9_motion(const Context& ctx, const seqsim::Protocol& p,
                                 const std::string& level);

// spin_history.csv: Fig 9 moderate and the through-slab case, spin history on and off.
std::vector<PlannedScan> spin_history_scans(const Context& ctx);
void run_spin_history(Context& ctx);
void run_fig8(Context& ctx);  // also writes table1.csv / table1.md
void run_fig9(Context& ctx);
// loop_kinds.csv: each tracker kind's loop on fig9-moderate, without and with prediction and the
// gate (run_fig9 calls it).
void run_loop_kinds(Context& ctx);
void run_ablation(Context& ctx);
void write_report(Context& ctx);
// The dry run's listing: the plan table, the totals and the estimated wall time on `threads` cores.
std::string plan_summary(const ScanRunner& scans, double other_cpu_s,
                         int threads);  // summary.csv, plots, report.html

// Small shared helpers.
void ensure_dir(const std::string& path);
float image_max(const recon::Image3& img);
void write_text_atomic(const std::string& path, const std::string& text);
void run_python(const Context& ctx, const std::string& script,
                const std::vector<std::string>& args);
// Runs `task` on ctx.worker (or inline when there is none).
void post_task(Context& ctx, std::function<void()> task);
// Waits for ctx.worker's tasks when it goes out of scope, however the scope is left (the tasks
// refer to the scope's locals); an exception of a task is rethrown only by an explicit
// ctx.worker->wait().
struct WorkerDrain {
  Context& ctx;
  ~WorkerDrain();
};
// Mean of the applied rotations over the final-orientation window (after the truth last moved).
Eigen::Quaterniond final_window_rotation(const std::vector<loop::ScanLogRow>& log,
                                         const phantoms::Trajectory& truth, bool applied);

}  // namespace pmc::experiments
