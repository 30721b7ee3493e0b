#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <optional>

#include "command.hpp"
#include "experiments/loop_measure.hpp"
#include "experiments/reproduce.hpp"
#include "pmc/core/error.hpp"
#include "pmc/core/limits.hpp"
#include "pmc/recon/frame_calibration.hpp"

namespace {

const char* kUsage =
    "usage: pmcsim reproduce [fig8|table1|fig9|all] [--quick] [--dry-run] [--out DIR] [--seed N] "
    "[--threads N]\n"
    "                        [--no-overlap]\n"
    "Reproduces the paper's Fig 8, Table I, Fig 9 and an ablation of the device's imperfections,\n"
    "each against the ground truth, and writes DIR/report.html (default: all into results/).\n"
    "--quick uses the `quick` protocol for every scan (CI-sized; the numbers are not the "
    "paper's).\n"
    "--dry-run runs only the TR loops and lists every scan's engine plan (time nodes, fine grid,\n"
    "chunks) with an estimated CPU cost and the total; writes nothing.\n"
    "Engine overrides (error-budget studies, docs/reproduce.md): --effects LIST, --coils N,\n"
    "--node-spacing-deg X (default 4), --node-tolerance-deg X (default 0.4), --readout-segments N\n"
    "(default 4), --levels LIST (Fig 9 levels, default mild,moderate,strong,severe),\n"
    "--tests LIST (Fig 8 tests, default 0,1,2,3,4), --query-delays FILE (the virtual clock's "
    "round trips,\n"
    "default the recorded data/query_delay_us.csv; `pmcsim query --record-delays` writes one).\n"
    "--frame FRAME.txt: the sensor-to-scanner frame X (`pmcsim calibrate-frame`) applied to every\n"
    "tracker-corrected scan. fig8 also writes frame_pairs.csv (Table I's sensor and registration\n"
    "rotations) and frame_calibration.csv (X fitted leave-one-out, each test judged by the "
    "others'\n"
    "fit; docs/frame-calibration.md).\n"
    "`all` first measures the loop with real processes (device --realtime -> pty -> tracker, a\n"
    "real-time TR loop of 7296 TRs, 1024 with --quick, --loop-trs N to choose, and 10000\n"
    "queries): summary.csv's loop_* keys.\n"
    "Registrations, comparisons and plots of finished scans, and the ablation's TR loops, run on "
    "an\n"
    "idle-priority thread while the next scans run (same results); --no-overlap runs them in "
    "line.\n"
    "Files: DIR/table1.csv, table1.md, fig8_metrics.csv, fig9_metrics.csv, ablation.csv,\n"
    "compliance_sweep.csv, spin_history.csv (all, with Fig 9 moderate), fig8/, "
    "fig9/, figures/, "
    "report.html";

std::vector<std::string> split_commas(const std::string& text) {
  std::vector<std::string> out(1);
  for (char c : text) {
    if (c == ',')
      out.emplace_back();
    else
      out.back() += c;
  }
  return out;
}

std::vector<std::string> parse_levels(const std::string& text) {
  std::vector<std::string> out = split_commas(text);
  for (const std::string& item : out)
    if (item != "mild" && item != "moderate" && item != "strong" && item != "severe")
      throw pmc::bad_input("reproduce: --levels item '" + item +
                           "' must be mild, moderate, strong or severe");
  return out;
}

std::vector<int> parse_tests(const std::string& text) {
  std::vector<int> out;
  for (const std::string& item : split_commas(text)) {
    if (item.size() != 1 || item[0] < '0' || item[0] > '4')
      throw pmc::bad_input("reproduce: --tests item '" + item + "' must be one of 0, 1, 2, 3, 4");
    out.push_back(item[0] - '0');
  }
  return out;
}

int run_reproduce(pmc::cli::Args& args) {
  using namespace pmc::experiments;
  ReproduceOptions o;
  if (args.positionals().size() > 1)
    throw pmc::bad_input("reproduce: takes one target, got several");
  if (!args.positionals().empty()) o.what = args.positionals()[0];
  if (o.what != "fig8" && o.what != "table1" && o.what != "fig9" && o.what != "all")
    throw pmc::bad_input("reproduce: target " + o.what + " must be fig8, table1, fig9 or all");
  o.quick = args.flag("--quick");
  o.dry_run = args.flag("--dry-run");
  const bool overlap = !args.flag("--no-overlap");
  o.out_dir = args.get_or("--out", "results");
  const long seed = args.get_int("--seed", 1);
  o.threads = int(args.get_int("--threads", 2));
  if (auto e = args.get("--effects")) o.effects = *e;
  if (args.get("--coils")) o.coils = int(args.get_int("--coils", 8));
  if (args.get("--readout-segments"))
    o.readout_segments = int(args.get_int("--readout-segments", 4));
  if (auto l = args.get("--levels")) o.fig9_levels = parse_levels(*l);
  if (auto t = args.get("--tests")) o.fig8_tests = parse_tests(*t);
  if (auto f = args.get("--query-delays")) o.query_delays = pmc::loop::read_query_delays(*f);
  const std::string frame = args.get_or("--frame", "");
  if (args.get("--loop-trs")) {
    const long n = args.get_int("--loop-trs", 7296);
    if (n < 100 || n > 1000000)
      throw pmc::bad_input("reproduce: --loop-trs=" + std::to_string(n) +
                           " must be in 100..1000000");
    o.loop_trs = int(n);
  }
  if (args.get("--node-spacing-deg"))
    o.node_spacing_deg = args.get_double("--node-spacing-deg", 4.0);
  if (args.get("--node-tolerance-deg"))
    o.node_tolerance_deg = args.get_double("--node-tolerance-deg", 0.4);
  args.finish();
  if (!frame.empty()) o.frame = pmc::recon::read_frame(frame);
  if (seed < 0) throw pmc::bad_input("reproduce: --seed=" + std::to_string(seed) + " must be >= 0");
  using pmc::core::range_text;
  if (o.threads < 1 || o.threads > pmc::core::kMaxThreads)
    throw pmc::bad_input("reproduce: --threads must be in " + range_text(pmc::core::kMaxThreads));
  if (o.coils && (*o.coils < 1 || *o.coils > pmc::core::kMaxCoils))
    throw pmc::bad_input("reproduce: --coils=" + std::to_string(*o.coils) + " must be in " +
                         range_text(pmc::core::kMaxCoils));
  if (o.readout_segments &&
      (*o.readout_segments < 1 || *o.readout_segments > pmc::core::kMaxReadoutSegments))
    throw pmc::bad_input("reproduce: --readout-segments=" + std::to_string(*o.readout_segments) +
                         " must be in " + range_text(pmc::core::kMaxReadoutSegments));
  for (const auto& [name, v] : {std::pair{"--node-spacing-deg", o.node_spacing_deg},
                                {"--node-tolerance-deg", o.node_tolerance_deg}})
    if (v && !(*v > 0 && *v <= 90))
      throw pmc::bad_input(std::string("reproduce: ") + name + "=" + std::to_string(*v) +
                           " must be in (0, 90]");
  o.seed = std::uint64_t(seed);
  const char* scripts = std::getenv("PMCSIM_SCRIPTS_DIR");
  o.scripts_dir = scripts ? scripts : PMC_SOURCE_DIR "/scripts";
  o.paper_dir = PMC_SOURCE_DIR "/docs/paper";

  Context ctx;
  ctx.opt = o;
  ctx.phantom = pmc::phantoms::make_phantom("pineapple");
  const bool fig8 = o.what != "fig9", fig9 = o.what == "fig9" || o.what == "all";
  const bool ablation = o.what == "table1" || o.what == "all";
  ScanRunner scans;
  ctx.scans = &scans;
  std::vector<PlannedScan> list;
  if (fig8) list = fig8_scans(ctx);
  if (fig9)
    for (auto& s : fig9_scans(ctx)) list.push_back(std::move(s));
  // Spin history beside Fig 9 moderate: in `all` runs whose levels include it.
  const bool spin_history = o.what == "all" && std::find(o.fig9_levels.begin(), o.fig9_levels.end(),
                                                         "moderate") != o.fig9_levels.end();
  if (spin_history)
    for (auto& s : spin_history_scans(ctx)) list.push_back(std::move(s));
  std::fprintf(stderr, "reproduce: planning %zu scans (TR loops only)\n", list.size());
  scans.prepare(std::move(list), ctx.phantom);
  ctx.ablation_job_units = std::max(0.1, scans.mean_tr_loop_cpu_s("fig8"));
  const double other_units =
      (fig8 ? double(o.fig8_tests.size()) * kRegistrationUnits : 0.0) +
      (ablation ? (kAblationJobs + kComplianceSweepJobs) * ctx.ablation_job_units : 0.0);
  if (o.dry_run) {
    std::printf("%s", plan_summary(scans, other_units, o.threads).c_str());
    return 0;
  }
  Progress progress(scans.estimated_cpu_s() + other_units);
  ctx.progress = &progress;
  std::optional<IdleWorker> worker;  // after progress: its tasks report to it
  if (overlap) {
    worker.emplace();
    ctx.worker = &*worker;
    ctx.summary["post_processing"] = worker->idle_class()
                                         ? "overlapped with the scans (SCHED_IDLE thread)"
                                         : "overlapped with the scans (nice 19 thread)";
  } else {
    ctx.summary["post_processing"] = "in line (--no-overlap)";
  }
  ensure_dir(o.out_dir);
  // The selection, so a reader of the files knows which tests and levels a run holds (a run of
  // --tests / --levels is a subset, not an incomplete run).
  if (fig8) {
    std::string tests;
    for (int t : o.fig8_tests) tests += (tests.empty() ? "" : ",") + std::to_string(t);
    ctx.summary["fig8_tests"] = tests;
  }
  if (fig9) {
    std::string levels;
    for (const auto& l : o.fig9_levels) levels += (levels.empty() ? "" : ",") + l;
    ctx.summary["fig9_levels"] = levels;
  }
  if (o.what == "all") {
    // On quiet cores, before any engine work: the loop with real processes (measured, reported
    // beside the model's values; a failure is reported, not fatal).
    LoopMeasureOptions lo;
    lo.trs = o.loop_trs.value_or(o.quick ? 1024 : 7296);
    lo.seed = o.seed;
    if (const char* exe = std::getenv("PMCSIM_LOOP_EXE")) lo.pmcsim_exe = exe;  // default: this one
    std::fprintf(stderr, "reproduce: measuring the loop (real processes, %d TRs)\n", lo.trs);
    const LoopMeasurement lm = measure_loop(lo);
    if (!lm.ok) std::fprintf(stderr, "reproduce: loop not measured: %s\n", lm.reason.c_str());
    add_loop_summary(ctx.summary, lo, lm);
  }
  if (fig8) run_fig8(ctx);
  // The ablation's 105 TR loops and the compliance sweep's 20 (no physics, virtual clock: the same
  // results however they are scheduled) overlap Fig 9's scans on the idle worker; in line without
  // one.
  if (ablation) post_task(ctx, [&ctx] { run_ablation(ctx); });
  if (fig9) run_fig9(ctx);
  if (spin_history) run_spin_history(ctx);
  if (ctx.worker) ctx.worker->wait();
  write_text_atomic(o.out_dir + "/scans.csv", scans.csv());
  write_report(ctx);
  std::printf("reproduce: %s%s in %.1f s -> %s/report.html\n", o.what.c_str(),
              o.quick ? " (quick)" : "", progress.elapsed_s(), o.out_dir.c_str());
  for (const auto& [k, v] : ctx.summary) std::printf("  %s = %s\n", k.c_str(), v.c_str());
  return 0;
}

}  // namespace

PMC_REGISTER_COMMAND("reproduce",
                     "reproduce the paper's Fig 8, Table I, Fig 9 (+ ablation, report.html)",
                     kUsage, {"--quick", "--dry-run", "--no-overlap"}, run_reproduce);
