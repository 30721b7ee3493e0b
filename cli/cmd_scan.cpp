#include <signal.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <sstream>

#include "command.hpp"
#include "experiments/scan_source.hpp"
#include "pmc/core/error.hpp"
#include "pmc/core/limits.hpp"
#include "pmc/loop/scan_log.hpp"
#include "pmc/phantoms/motion.hpp"
#include "pmc/phantoms/phantom.hpp"
#include "pmc/phantoms/scanner.hpp"
#include "pmc/recon/frame_calibration.hpp"
#include "pmc/seqsim/engine.hpp"
#include "pmc/seqsim/fft_table.hpp"
#include "pmc/seqsim/raw_writer.hpp"
#include "tracker_kind_args.hpp"

namespace {

const char* kUsage =
    "usage: pmcsim scan [--protocol fig8|fig9|quick|FILE.toml] [--phantom NAME] [--motion "
    "NAME|FILE.csv]\n"
    "                   [--correction none|truth|FILE.csv] [--coils N] [--snr X] [--effects "
    "all|none|LIST]\n"
    "                   [--seed N] [--noise-seed N] [--threads N] [--fft-table TABLE.csv]\n"
    "                   [--node-reuse on|off] [--first-pose-frame on|off] [--dof 3|6] -o RAW.h5\n"
    "Simulates a 3D RF-spoiled GRE of a moving phantom and writes ISMRMRD raw data.\n"
    "Defaults: --protocol quick --phantom pineapple --motion stationary --correction truth --coils "
    "8\n"
    "          --snr 40 --effects all (= coils,b0,b1,slab,noise,t2star,spinhistory; gradnl is "
    "opt-in) --seed 1\n"
    "          --threads 2 -o scan.h5\n"
    "Closed loop: --correction tracker [--clock virtual|realtime] [--tracker ADDR:PORT]\n"
    "          [--epoch-unix-s T] [--imperfections all|calibratable|none] [--miss-policy "
    "hold|reference|abort]\n"
    "          [--query-offset-ms X] [--log SCANLOG.csv] [--kind K ...] [--predict "
    "none|constant-rate]\n"
    "          [--reject-deg X] [--reject-mm Y]. virtual (default) runs device, link, tracker "
    "parser,\n"
    "          store and protocol on the scan's clock in-process; realtime queries a running "
    "`pmcsim tracker`\n"
    "          on the TR grid. The last stdout line is the scan summary (trs= misses= age_... "
    "err_... delay_fit_ms=).\n"
    "          Real time without --epoch-unix-s: scan time 0 is the tracker's device epoch "
    "(protocol v2;\n"
    "          the device must send --packet pose or be a pose --kind), waited for up to 3 s; "
    "stdout says\n"
    "          which (epoch: source=...). --dof 6 shifts the FOV with a 6-DOF device's "
    "translation.\n"
    "--effects LIST: comma list of coils,b0,b1,slab,noise,t2star,gradnl,spinhistory (the effects "
    "that are on);\n"
    "          all,gradnl = the defaults plus gradient nonlinearity (the scanner's 2 mm at 100 mm, "
    "rebuilt per\n"
    "          time node: docs/engine.md).\n"
    "--frame FRAME.txt: the sensor-to-scanner frame X from `pmcsim calibrate-frame`; the source's\n"
    "          rotations become X*G*X^T and a 6-DOF source's FOV shift X*shift\n"
    "          (docs/frame-calibration.md).\n"
    "--snr: mean flesh signal / noise SD of the stationary combined magnitude image.\n"
    "--noise-seed: the receiver noise's own draw (>= 0; default: --seed, as without it); the\n"
    "          noiseless k-space depends on --seed only, so two scans that differ only in\n"
    "          --noise-seed differ by independent noise (docs/engine.md).\n"
    "--node-reuse on|off: a segment between time nodes may end at an earlier node's pose, so a\n"
    "          motion that revisits poses pays for the poses it covers (default on; off: a node\n"
    "          wherever the path needs one; docs/engine.md, Time nodes).\n"
    "--first-pose-frame on|off: a scan corrected with the true pose from a rotated first pose is\n"
    "          simulated with the phantom in that pose's frame, where its readouts run along x\n"
    "          (the separable path; default on; off: the object frame; docs/engine.md).\n"
    "--packet paper|extended|pose: the virtual VectOrient device's packets (default paper; pose\n"
    "          carries the gyro's angular rate, which --predict then uses).\n"
    "--predict constant-rate: each line's pose extrapolated from the reply's sample time to its\n"
    "          echo by the reply's angular rate (translation: the last two estimates' velocity).\n"
    "--device-latency-ms X: with --clock realtime, the device's sample → receipt latency the\n"
    "          prediction places each estimate's sample time by (default: the VectOrient "
    "device's,\n"
    "          3.7 ms + its packet's wire time; an optical tracker's is its own).\n"
    "--reject-deg X --reject-mm Y: a pose that jumps more than X degrees or Y mm per update from\n"
    "          the last accepted one is held, not applied (status REJECTED, summary rejected=).\n"
    "          0 (default): no gate. docs/realtime.md, \"Prediction and the rejection gate\".\n"
    "--dof 3|6: degrees of freedom corrected: 3 rotates the gradients (the paper), 6 also shifts\n"
    "          the FOV with the translation (receiver phase and frequency, RF frequency), as\n"
    "          commercial systems do; needs truth or a 6-DOF tracker (docs/engine.md, FOV shift).\n"
    "          Scan log columns applied_t_mm_x..z, t_err_mm; summary t_err_rms_mm=.\n"
    "--fft-table: FFTW's speed per length as written by bench_fft_sizes (CSV "
    "length,ns_per_point);\n"
    "          the NUFFT's oversampled lengths are then chosen for speed on the machine that "
    "measured it.\n"
    "          Default: the next even 2,3,5-smooth length, the same on every machine "
    "(docs/engine.md).\n"
    "SIGINT: the lines done so far are written to RAW.h5.partial, whose header says 'incomplete: N "
    "of M\n"
    "          lines'; exit 130; nothing under RAW.h5. A second SIGINT exits at once.";

// Set by SIGINT; SA_RESETHAND makes a second SIGINT take the default action (exit at once).
std::atomic<bool> g_interrupted{false};
static_assert(std::atomic<bool>::is_always_lock_free, "the SIGINT flag must be async-signal-safe");
extern "C" void on_sigint(int) { g_interrupted.store(true); }

void install_sigint_handler() {
  struct sigaction sa {};
  sa.sa_handler = on_sigint;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESETHAND;
  sigaction(SIGINT, &sa, nullptr);
}

pmc::phantoms::Trajectory load_motion(const std::string& spec, double duration_s, unsigned seed) {
  if (spec.size() > 4 && spec.substr(spec.size() - 4) == ".csv")
    return pmc::phantoms::read_motion_csv(spec);
  return pmc::phantoms::make_scenario(spec, duration_s, seed);
}

struct ScanArgs {
  std::string out, protocol, phantom, motion, correction, log;
  int dof = 3;
  pmc::seqsim::EngineOptions engine;
  pmc::experiments::SourceRequest source;
};

ScanArgs parse(pmc::cli::Args& args) {
  using pmc::bad_input;
  ScanArgs a;
  a.out = args.get_or("-o", "scan.h5");
  a.protocol = args.get_or("--protocol", "quick");
  a.phantom = args.get_or("--phantom", "pineapple");
  a.motion = args.get_or("--motion", "stationary");
  a.correction = args.get_or("--correction", "truth");
  a.dof = pmc::seqsim::parse_dof(args.get_or("--dof", "3"));
  a.engine.physics.effects = pmc::seqsim::Effects::parse(args.get_or("--effects", "all"));
  a.engine.physics.n_coils = int(args.get_int("--coils", 8));
  a.engine.physics.snr = args.get_double("--snr", 40);
  const long seed = args.get_int("--seed", 1);
  const bool has_noise_seed = args.get("--noise-seed").has_value();
  const long noise_seed = args.get_int("--noise-seed", 0);
  auto& req = a.source;
  req.correction = a.correction;
  req.clock = args.get_or("--clock", "virtual");
  req.tracker_endpoint = args.get_or("--tracker", "");
  if (args.get("--epoch-unix-s")) req.epoch_unix_s = args.get_double("--epoch-unix-s", 0);
  req.imperfections = args.get_or("--imperfections", "all");
  req.miss_policy = args.get_or("--miss-policy", "hold");
  req.query_offset_ms = args.get_double("--query-offset-ms", 0);
  req.kind = pmc::cli::read_tracker_kind(args);
  req.predict = pmc::loop::parse_prediction(args.get_or("--predict", "none"));
  // The virtual device's packets; a pose kind sends pose packets.
  req.packet = args.get_or("--packet", req.kind.pose_kind() ? "pose" : "paper");
  req.gate.max_deg = args.get_double("--reject-deg", 0);
  req.gate.max_mm = args.get_double("--reject-mm", 0);
  if (args.get("--device-latency-ms"))
    req.device_latency_ms = args.get_double("--device-latency-ms", 0);
  a.log = args.get_or("--log", "");
  a.engine.resources.threads = int(args.get_int("--threads", 2));
  const std::string fft_table = args.get_or("--fft-table", "");
  const std::string node_reuse = args.get_or("--node-reuse", "on");
  const std::string first_pose = args.get_or("--first-pose-frame", "on");
  const std::string frame = args.get_or("--frame", "");
  args.finish();
  if (!frame.empty()) req.frame = pmc::recon::read_frame(frame);
  for (const auto& [flag, value] :
       {std::pair{"--node-reuse", node_reuse}, {"--first-pose-frame", first_pose}})
    if (value != "on" && value != "off")
      throw bad_input(std::string(flag) + "=" + value + " must be on or off");
  a.engine.accuracy.node_reuse = node_reuse == "on";
  a.engine.accuracy.first_pose_frame = first_pose == "on";
  if (!fft_table.empty())
    a.engine.accuracy.fft_table =
        std::make_shared<const pmc::seqsim::FftTable>(pmc::seqsim::FftTable::read(fft_table));
  const auto& e = a.engine;
  if (e.physics.n_coils < 1 || e.physics.n_coils > pmc::core::kMaxCoils)
    throw bad_input("--coils=" + std::to_string(e.physics.n_coils) + " must be in " +
                    pmc::core::range_text(pmc::core::kMaxCoils));
  if (!(e.physics.snr > 0))
    throw bad_input("--snr=" + std::to_string(e.physics.snr) + " must be > 0");
  if (seed < 0) throw bad_input("--seed=" + std::to_string(seed) + " must be >= 0");
  if (noise_seed < 0)
    throw bad_input("--noise-seed=" + std::to_string(noise_seed) + " must be >= 0");
  if (e.resources.threads < 1 || e.resources.threads > pmc::core::kMaxThreads)
    throw bad_input("--threads=" + std::to_string(e.resources.threads) + " must be in " +
                    pmc::core::range_text(pmc::core::kMaxThreads));
  a.engine.physics.seed = std::uint64_t(seed);
  if (has_noise_seed) a.engine.physics.noise_seed = std::uint64_t(noise_seed);
  req.seed = std::uint64_t(seed);
  return a;
}

void print_loop_stats(const pmc::experiments::SourceChoice& choice) {
  if (choice.virtual_tracker) {
    const auto& c = choice.virtual_tracker->parser_counters();
    std::printf("tracker: packets_good=%llu rejected=%llu resync_bytes=%llu lost=%llu\n",
                (unsigned long long)c.good, (unsigned long long)c.rejected,
                (unsigned long long)c.resync_bytes, (unsigned long long)c.lost);
  }
  if (choice.realtime_tracker) {
    const auto& st = choice.realtime_tracker->stats();
    std::printf("%s\n", choice.realtime_tracker->epoch().line().c_str());
    std::printf(
        "realtime: tr_grid_drift_max_ms=%.3f mean_ms=%.3f last_ms=%.3f reconnects=%d no_data=%d\n",
        st.max_drift_ms, st.mean_drift_ms, st.last_drift_ms, st.reconnects, st.no_data);
  }
}

// The physics for the lines the TR loop played. A real-time loop stopped by SIGINT played only its
// first TRs: those lines are simulated (a second SIGINT then exits at once). A virtual loop is not
// interruptible; SIGINT during the engine stops it through its cancel flag (the lines complete so
// far, in TR order, are kept).
struct Simulated {
  pmc::seqsim::KSpace ks;
  pmc::seqsim::EngineStats stats;
  int done = 0;  // lines complete, in TR order
};

Simulated simulate_played(pmc::seqsim::ScanPlan& plan, const pmc::phantoms::Phantom& phantom,
                          const pmc::experiments::SourceChoice& choice,
                          pmc::seqsim::EngineOptions engine) {
  Simulated s;
  const bool loop_stopped = g_interrupted.load();
  if (choice.realtime_tracker) plan.lines.resize(choice.realtime_tracker->records().size());
  if (loop_stopped && !choice.realtime_tracker) plan.lines.clear();
  if (plan.lines.empty()) return s;
  if (!loop_stopped) engine.hooks.cancel = &g_interrupted;
  s.ks = pmc::seqsim::simulate(plan, phantom, choice.scanner, engine, &s.stats);
  s.done =
      std::min(int(plan.lines.size()), s.ks.n_lines);  // the engine sizes k-space by the protocol
  if (!loop_stopped && g_interrupted.load()) s.done = std::min(s.done, s.ks.n_lines_complete);
  plan.lines.resize(std::size_t(s.done));
  return s;
}

int run_scan(pmc::cli::Args& cli_args) {
  using namespace pmc;
  const auto t0 = std::chrono::steady_clock::now();
  install_sigint_handler();
  ScanArgs a = parse(cli_args);
  a.engine.hooks.progress = [](const std::string& s) { std::cerr << s << "\n"; };
  a.source.cancel = &g_interrupted;
  const seqsim::Protocol protocol = seqsim::resolve_protocol(a.protocol);
  const phantoms::Phantom phantom = phantoms::make_phantom(a.phantom);
  const phantoms::Trajectory motion =
      load_motion(a.motion, protocol.scan_duration_s(), unsigned(a.engine.physics.seed));
  seqsim::check_writable(a.out);
  auto choice = experiments::make_scan_source(
      a.source, protocol, motion,
      phantoms::ScannerGeometry::defaults(std::max(a.engine.physics.n_coils, 1)));
  seqsim::check_dof(a.dof, *choice.source);  // before any output: one line and exit 2
  // The real-time TR grid's scan time 0 (--epoch-unix-s or the tracker's device epoch), also
  // before any output: an epoch in the past or none from the tracker is one line and exit 2.
  if (choice.realtime_tracker) choice.realtime_tracker->set_epoch(seqsim::tr_timing(protocol, 0));
  std::cerr << "scan: " << protocol.name << ", " << protocol.n_lines() << " lines x "
            << protocol.n_readout() << " samples, phantom " << a.phantom << ", motion " << a.motion
            << ", correction " << choice.source->name() << ", effects "
            << a.engine.physics.effects.str() << "\n";
  seqsim::ScanPlan plan = seqsim::plan_scan(protocol, motion, *choice.source, a.dof);
  if (choice.realtime_tracker && a.dof == 6 && !choice.realtime_tracker->records().empty() &&
      choice.realtime_tracker->stats().translations == 0)
    std::cerr << "scan: --dof 6: no tracker reply carried a translation (the device is "
                 "rotation-only): the FOV shift stayed 0\n";
  const Simulated sim = simulate_played(plan, phantom, choice, a.engine);
  const bool complete = !g_interrupted.load() && sim.done == protocol.n_lines();
  const auto log_rows = loop::build_scan_log(plan, choice.records(), choice.status);
  const auto summary = loop::summarize_scan_log(log_rows, motion);
  seqsim::RawInfo info{a.phantom,
                       a.motion,
                       a.correction,
                       a.engine.physics.effects.str(),
                       a.engine.physics.seed,
                       a.engine.physics.effects.noise ? a.engine.physics.snr : 0.0,
                       Eigen::Vector3d::Zero(),
                       a.engine.physics.noise_seed,
                       a.dof};
  if (complete)
    seqsim::write_ismrmrd(a.out, plan, sim.ks, info);
  else
    seqsim::write_ismrmrd_incomplete(a.out, plan, sim.ks, info, protocol.n_lines());
  if (!a.log.empty()) loop::write_scan_log(a.log, log_rows, summary, complete);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf(
      "scan: protocol=%s lines=%d samples=%d coils=%d effects=%s nodes=%d wall_s=%.2f out=%s\n",
      protocol.name.c_str(), sim.done, sim.ks.n_samples, sim.ks.n_coils,
      a.engine.physics.effects.str().c_str(), sim.stats.n_nodes, wall,
      (complete ? a.out : a.out + ".partial").c_str());
  print_loop_stats(choice);
  std::printf("%s\n", summary.line().c_str());
  if (complete) return 0;
  std::fflush(stdout);
  std::cerr << "pmcsim scan: interrupted: " << a.out << ".partial holds " << sim.done << " of "
            << protocol.n_lines() << " lines (incomplete; nothing written to " << a.out << ")\n";
  return 130;
}

}  // namespace

PMC_REGISTER_COMMAND("scan", "simulate a 3D GRE scan of a moving phantom -> ISMRMRD raw data",
                     std::string(kUsage) + "\n" + pmc::cli::tracker_kind_usage() +
                         "          With --correction tracker (virtual clock); optical and "
                         "navigator allow --dof 6.",
                     {}, run_scan);
