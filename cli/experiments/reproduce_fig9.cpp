// Fig 9: stationary, corrected and uncorrected (the same motion replayed without updates) for
// motion from mild to severe, with orientation and angular-rate plots.
#include <array>
#include <cstdio>
#include <memory>

#include "pmc/recon/compare.hpp"
#include "pmc/recon/nifti.hpp"
#include "pmc/recon/panels.hpp"
#include "reproduce.hpp"

namespace pmc::experiments {

namespace {

const char* const kKinds[3] = {"stationary", "corrected", "uncorrected"};

std::string scan_label(const std::string& level, int kind) {
  return "fig9 " + level + " " + kKinds[kind];
}

}  // namespace

phantoms::Trajectory fig9_motion(const Context& ctx, const seqsim::Protocol& p,
                                 const std::string& level) {
  return phantoms::make_scenario("fig9-" + level, p.scan_duration_s(), unsigned(ctx.opt.seed));
}

namespace {

// Time nodes per level (docs/reproduce.md, "Error budget per level"): measured against 1° / 0.05°
// nodes on the quick protocol with all effects and 8 coils, 12° / 2° moves the corrected NRMSE by
// +1.8e-4 at severe and −3.8e-4 at strong (≤ 0.3 of the 1.3e-3 budget; 16° / 3° is over it at
// severe); mild at 8° / 1° uses 88 % of the budget and moderate at 8° / 1° is over it (−1.6e-3),
// so mild and moderate keep 4° / 0.4°.
ScanSpec level_spec(ScanSpec s, const std::string& level, const ReproduceOptions& o) {
  if (!o.node_spacing_deg && !o.node_tolerance_deg && (level == "strong" || level == "severe"))
    set_nodes(s.engine, kCoarseNodes);
  return s;
}

}  // namespace

std::vector<PlannedScan> fig9_scans(const Context& ctx) {
  const seqsim::Protocol protocol = fig9_protocol(ctx.opt);
  std::vector<PlannedScan> out;
  for (const std::string& level : ctx.opt.fig9_levels) {
    const auto motion = fig9_motion(ctx, protocol, level);
    // The stationary reference holds the first pose; the scanner runs its closed loop as usual.
    // One fine grid per level: the differences are then physics, not the B0 model's grid
    // dependence.
    const std::string grid = "fig9 " + level;
    // Each scan its own noise (role "fig9/<level>/<kind>"); the stationary one also the noise
    // floor's repeats.
    auto spec = [&](const phantoms::Trajectory& m, Correction c, int kind) {
      ScanSpec s = level_spec(base_spec(ctx, protocol, m, c), level, ctx.opt);
      s.noise_role = "fig9/" + level + "/" + kKinds[kind];
      s.noise_repeats = kind == 0 ? kNoiseRepeats : 0;
      return s;
    };
    out.push_back(
        {scan_label(level, 0), spec(held_pose(motion, 0.0), Correction::kTracker, 0), grid});
    out.push_back({scan_label(level, 1), spec(motion, Correction::kTracker, 1), grid});
    out.push_back({scan_label(level, 2), spec(motion, Correction::kNone, 2), grid});
  }
  return out;
}

void run_fig9(Context& ctx) {
  const std::string dir = ctx.opt.out_dir + "/fig9";
  const std::string figs = ctx.opt.out_dir + "/figures";
  ensure_dir(dir);
  ensure_dir(figs);
  std::string csv =
      "level,nrmse_corrected,nrmse_uncorrected,ssim_corrected,ssim_uncorrected,misses,trs,"
      "age_p50_ms,age_max_ms,err_rms_deg,err_max_deg,delay_fit_ms,nrmse_noise_floor,"
      "nrmse_noise_floor_sd,ssim_noise_floor,ssim_noise_floor_sd\n";
  int total_misses = 0, total_trs = 0;
  double age_max = 0;
  const std::size_t n_levels = ctx.opt.fig9_levels.size();
  std::vector<std::string> lines(n_levels);
  WorkerDrain drain{ctx};  // after `lines`: the tasks write into it
  for (std::size_t l = 0; l < n_levels; ++l) {
    const std::string& level = ctx.opt.fig9_levels[l];
    const std::string stem = dir + "/" + level;
    auto r = std::make_shared<std::array<ScanResult, 3>>();
    for (int i = 0; i < 3; ++i) {
      (*r)[i] = ctx.scans->run(scan_label(level, i), ctx.phantom, [&](double f) {
        ctx.progress->partial(scan_label(level, i) + " scan",
                              f * ctx.scans->units(scan_label(level, i)));
      });
      // Each image as soon as it exists (a long run that is stopped keeps what it has computed):
      // the scan log here (the plot task reads it; tasks may run two at a time), the NIfTI by the
      // idle worker while the next scan runs (its gzip is serial).
      if (i > 0)
        loop::write_scan_log(stem + "_" + kKinds[i] + ".scanlog.csv", (*r)[i].log, (*r)[i].summary);
      post_task(ctx, [r, i, stem] {
        recon::write_nifti((*r)[i].image, stem + "_" + kKinds[i] + ".nii.gz");
      });
      ctx.progress->step(scan_label(level, i) + " scan", ctx.scans->units(scan_label(level, i)));
    }
    const auto& s = (*r)[1].summary;
    total_misses += s.misses;
    total_trs += s.trs;
    age_max = std::max(age_max, s.age_max_ms);
    // Metrics, panels and plots overlap the next level's scans (idle worker).
    post_task(ctx, [&ctx, &lines, l, level, stem, figs, r] {
      const ScanResult &stat = (*r)[0], &corr = (*r)[1], &unc = (*r)[2];
      // One mask for all three (the noiseless stationary image's object), so each NRMSE sits
      // beside the floor of the same estimator.
      const auto mask = comparison_mask(stat);
      const auto mc = compare_masked(corr.image, stat.image, mask);
      const auto mu = compare_masked(unc.image, stat.image, mask);
      const NoiseFloor nf = noise_floor(stat, mask);
      const double hi = image_max(stat.image);
      const int z = stat.image.n[2] / 2;
      recon::write_png(
          recon::tile({{recon::render_slice(stat.image, 2, z, 0, hi),
                        recon::render_slice(recon::difference_display(corr.image, stat.image), 2, z,
                                            0, 1.0),
                        recon::render_slice(recon::difference_display(unc.image, stat.image), 2, z,
                                            0, 1.0)}}),
          figs + "/fig9_" + level + "_panels.png");
      run_python(
          ctx, "plots.py",
          {"motion", stem + "_corrected.scanlog.csv", figs + "/fig9_" + level + "_orientation.png",
           "--title", "Fig 9 " + level + ": orientation and angular rate"});
      char buf[640];
      const auto& cs = corr.summary;
      std::snprintf(buf, sizeof buf,
                    "%s,%.5f,%.5f,%.5f,%.5f,%d,%d,%.3f,%.3f,%.4f,%.4f,%.2f,%.5f,%.3g,%.5f,%.3g\n",
                    level.c_str(), mc.nrmse, mu.nrmse, mc.ssim, mu.ssim, cs.misses, cs.trs,
                    cs.age_p50_ms, cs.age_max_ms, cs.err_rms_deg, cs.err_max_deg, cs.delay_fit_ms,
                    nf.nrmse, nf.nrmse_sd, nf.ssim, nf.ssim_sd);
      lines[l] = buf;
    });
  }
  if (ctx.worker) ctx.worker->wait();  // rethrows a task's failure
  for (const auto& line : lines) csv += line;
  write_text_atomic(ctx.opt.out_dir + "/fig9_metrics.csv", csv);
  ctx.summary["missed_updates"] = std::to_string(total_misses) + " of " +
                                  std::to_string(total_trs) + " (" +
                                  std::to_string(ctx.opt.fig9_levels.size()) + " corrected scans)";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.2f (max age, sample to gradient update)", age_max);
  ctx.summary["latency_bound_ms"] = buf;
  run_loop_kinds(ctx);
}

namespace {

struct LoopVariant {
  board::TrackerKind kind;
  loop::Prediction predict;
  bool gate;
};

}  // namespace

// The loop by tracker kind on fig9-moderate (the TR loop only: the per-line errors against the
// ground truth, docs/reproduce.md "The loop by tracker kind"): each kind without and with
// constant-rate prediction, and with the rejection gate (2° / 1 mm per update) on top; the pose
// kinds correct six degrees of freedom, the VectOrient device three.
void run_loop_kinds(Context& ctx) {
  const seqsim::Protocol protocol = fig9_protocol(ctx.opt);
  const auto motion = fig9_motion(ctx, protocol, "moderate");
  std::string csv =
      "kind,dof,predict,gate,trs,misses,rejected,err_rms_deg,err_rms_deg_moving,err_rms_deg_static,"
      "err_rms_deg_unpredicted,delay_fit_ms,t_err_rms_mm\n";
  for (const board::TrackerKind kind :
       {board::TrackerKind::kVectorient, board::TrackerKind::kOptical,
        board::TrackerKind::kNavigator}) {
    for (const LoopVariant v : {LoopVariant{kind, loop::Prediction::kNone, false},
                                LoopVariant{kind, loop::Prediction::kConstantRate, false},
                                LoopVariant{kind, loop::Prediction::kConstantRate, true}}) {
      ScanSpec s = base_spec(ctx, protocol, motion, Correction::kTracker);
      s.physics = false;
      s.kind = v.kind;
      s.dof = v.kind == board::TrackerKind::kVectorient ? 3 : 6;
      s.tracker.predict = v.predict;
      if (v.gate) s.tracker.gate = loop::RejectionGate{2.0, 1.0};
      const ScanResult r = run_tr_loop(s);
      const loop::ScanLogSummary& m = r.summary;
      char line[512];
      std::snprintf(line, sizeof line, "%s,%d,%s,%s,%d,%d,%d,%.4f,%.4f,%.4f,%.4f,%.2f,%.4f\n",
                    board::tracker_kind_name(v.kind), s.dof, loop::prediction_name(v.predict),
                    v.gate ? "2deg_1mm" : "off", m.trs, m.misses, m.rejected, m.err_rms_deg,
                    m.err_rms_deg_moving, m.err_rms_deg_static, m.err_rms_deg_unpredicted,
                    m.delay_fit_ms, m.t_err_rms_mm);
      csv += line;
    }
  }
  write_text_atomic(ctx.opt.out_dir + "/loop_kinds.csv", csv);
}

}  // namespace pmc::experiments
