#include "experiment.hpp"

#include "pmc/core/error.hpp"
#include "pmc/loop/frame_source.hpp"
#include "pmc/recon/reconstruct.hpp"

namespace pmc::experiments {

Correction parse_correction(const std::string& text) {
  if (text == "none") return Correction::kNone;
  if (text == "truth") return Correction::kTruth;
  if (text == "tracker") return Correction::kTracker;
  throw bad_input("correction=" + text + " must be none, truth or tracker");
}

board::DeviceConfig device_for(const ScanSpec& spec) {
  board::DeviceConfig cfg = board::DeviceConfig::defaults(spec.imperfections, spec.seed);
  if (spec.tweak_device) spec.tweak_device(cfg);
  return cfg;
}

phantoms::Trajectory held_pose(const phantoms::Trajectory& motion, double t_s) {
  return phantoms::Trajectory({phantoms::PoseSample{0.0, motion.at(t_s)}}, motion.centre_mm());
}

recon::KSpace to_recon_kspace(const seqsim::ScanPlan& plan, const seqsim::KSpace& ks) {
  const seqsim::Protocol& p = plan.protocol;
  recon::KSpace r;
  r.nro = ks.n_samples;
  r.nx = p.matrix[0];
  r.ny = p.matrix[1];
  r.nz = p.matrix[2];
  r.ncoils = ks.n_coils;
  r.fov_mm = p.fov_mm();
  r.tr_ms = p.tr_ms;
  r.te_ms = p.te_ms;
  r.flip_angle_deg = p.flip_deg;
  r.dwell_us = p.dwell_s() * 1e6;
  r.lines.reserve(plan.lines.size());
  for (const auto& l : plan.lines) {
    recon::KSpaceLine kl;
    kl.step1 = l.phase;
    kl.step2 = l.partition;
    kl.scan_counter = std::uint32_t(l.tr);
    kl.echo_time_s = l.t_echo_s;
    kl.read_dir_s = l.G.col(0);
    kl.phase_dir_s = l.G.col(1);
    kl.slice_dir_s = l.G.col(2);
    r.lines.push_back(kl);
  }
  r.data.assign(ks.data.begin(), ks.data.end());
  return r;
}

ScanResult run_scan(const ScanSpec& spec, const phantoms::Phantom& phantom) {
  ScanResult out = run_tr_loop(spec);
  if (spec.physics) run_physics(out, spec, phantom);
  return out;
}

void run_physics(ScanResult& out, const ScanSpec& spec, const phantoms::Phantom& phantom,
                 seqsim::EngineStats* stats) {
  simulate_physics({&out}, spec, phantom, stats);
  finish_physics(out, spec);
}

void simulate_physics(const std::vector<ScanResult*>& scans, const ScanSpec& spec,
                      const phantoms::Phantom& phantom, seqsim::EngineStats* stats) {
  seqsim::EngineOptions opt = spec.engine;
  opt.physics.seed = spec.seed;
  opt.hooks.defer_noise = !spec.noise_role.empty();
  std::vector<const seqsim::ScanPlan*> plans;
  plans.reserve(scans.size());
  for (const ScanResult* r : scans) plans.push_back(&r->plan);
  std::vector<seqsim::KSpace> ks =
      seqsim::simulate_shared(plans, phantom, scans.front()->scanner, opt, stats);
  for (std::size_t i = 0; i < scans.size(); ++i) scans[i]->kspace = std::move(ks[i]);
}

void finish_physics(ScanResult& out, const ScanSpec& spec) {
  if (!spec.noise_role.empty()) {
    if (spec.noise_repeats > 0) {
      out.noiseless = recon::reconstruct_sos(to_recon_kspace(out.plan, out.kspace));
      out.noise_repeats.clear();
      for (int k = 1; k <= spec.noise_repeats; ++k) {
        seqsim::KSpace ks = out.kspace;
        seqsim::add_receiver_noise(
            ks, seqsim::noise_seed_for(spec.seed, spec.noise_role + "#" + std::to_string(k)));
        out.noise_repeats.push_back(recon::reconstruct_sos(to_recon_kspace(out.plan, ks)));
      }
    }
    seqsim::add_receiver_noise(out.kspace, seqsim::noise_seed_for(spec.seed, spec.noise_role));
  }
  out.image = recon::reconstruct_sos(to_recon_kspace(out.plan, out.kspace));
  if (!spec.keep_kspace) out.kspace = seqsim::KSpace{};
}

void run_physics_shared(const std::vector<ScanResult*>& scans,
                        const std::vector<const ScanSpec*>& specs, const phantoms::Phantom& phantom,
                        seqsim::EngineStats* stats) {
  if (specs.size() != scans.size()) throw internal_error("run_physics_shared: one spec per scan");
  for (const ScanSpec* sp : specs)
    if (sp->noise_role.empty() != specs.front()->noise_role.empty())
      throw internal_error("run_physics_shared: either every scan has a noise role or none");
  simulate_physics(scans, *specs.front(), phantom, stats);
  for (std::size_t i = 0; i < scans.size(); ++i) finish_physics(*scans[i], *specs[i]);
}

ScanResult run_tr_loop(const ScanSpec& spec) {
  ScanResult out;
  const board::DeviceConfig device = device_for(spec);
  // The scanner both the device and the engine see: defaults with the device profile's tilts.
  out.scanner = board::scanner_for_board(
      phantoms::ScannerGeometry::defaults(std::max(spec.engine.physics.n_coils, 1)),
      device.board.mech);
  const double t_ref = seqsim::tr_timing(spec.protocol, 0).t_echo_s;
  std::unique_ptr<seqsim::OrientationSource> source;
  loop::VirtualTrackerSource* tracker_source = nullptr;
  std::string status = "NONE";
  if (spec.correction == Correction::kTracker) {
    loop::ClosedLoopConfig cfg;
    cfg.device = device;
    cfg.tracker = spec.tracker;
    cfg.tracker.seed = spec.seed;
    cfg.kind = spec.kind;
    if (spec.kind != board::TrackerKind::kVectorient)
      cfg.pose = spec.pose ? *spec.pose : board::PoseTrackerConfig::defaults(spec.kind, spec.seed);
    auto src = loop::make_virtual_tracker(spec.protocol, spec.motion, out.scanner, cfg);
    tracker_source = src.get();
    source = std::move(src);
    if (spec.frame) source = loop::with_frame(std::move(source), *spec.frame);
  } else {
    source = seqsim::make_orientation_source(
        spec.correction == Correction::kTruth ? "truth" : "none", spec.motion, t_ref);
    status = spec.correction == Correction::kTruth ? "TRUTH" : "NONE";
  }
  out.plan = seqsim::plan_scan(spec.protocol, spec.motion, *source, spec.dof);
  out.log =
      loop::build_scan_log(out.plan, tracker_source ? &tracker_source->records() : nullptr, status);
  out.summary = loop::summarize_scan_log(out.log, spec.motion);
  if (tracker_source) out.counters = tracker_source->parser_counters();
  return out;
}

}  // namespace pmc::experiments
