// Fig 8 / Table I: per test, images at the initial orientation, corrected with the move, and at
// the final orientation; registrations as in Section IV-B; sensor rotation from the replies the
// scanner received; all of it against the true rotation.
#include <array>
#include <cstdio>
#include <memory>
#include <sstream>

#include "pmc/core/error.hpp"
#include "pmc/recon/compare.hpp"
#include "pmc/recon/frame_calibration.hpp"
#include "pmc/recon/nifti.hpp"
#include "pmc/recon/panels.hpp"
#include "pmc/recon/register.hpp"
#include "reproduce.hpp"

namespace pmc::experiments {

namespace {

struct TableRow {
  int test = 0;
  recon::AxisAngle reg, sensor, truth;
  Eigen::Quaterniond q_reg = Eigen::Quaterniond::Identity();  // A: registration, final vs initial
  Eigen::Quaterniond q_sensor = Eigen::Quaterniond::Identity();  // B: the applied rotation's mean
  MaskedMetrics corrected, final_;  // registered corrected / final image against the initial
  NoiseFloor floor;                 // two initial scans that differ only in their noise
};

// fig8_metrics.csv: Fig 8's difference images as numbers, beside their noise floor.
std::string metrics_row(const TableRow& r) {
  char buf[512];
  // The SDs with three significant digits: they are far below the means' 1e-5 resolution.
  std::snprintf(buf, sizeof buf, "%d,%.5f,%.5f,%.5f,%.5f,%.5f,%.3g,%.5f,%.3g\n", r.test,
                r.corrected.nrmse, r.corrected.ssim, r.final_.nrmse, r.final_.ssim, r.floor.nrmse,
                r.floor.nrmse_sd, r.floor.ssim, r.floor.ssim_sd);
  return buf;
}

double axis_gap_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) * 180.0 / M_PI;
}

std::string csv_row(const TableRow& r) {
  char buf[512];
  std::snprintf(buf, sizeof buf, "%d,%.3f,%.4f,%.4f,%.4f,%.3f,%.4f,%.4f,%.4f,%.3f,%.4f,%.4f,%.4f\n",
                r.test, r.reg.angle_deg, r.reg.axis.x(), r.reg.axis.y(), r.reg.axis.z(),
                r.sensor.angle_deg, r.sensor.axis.x(), r.sensor.axis.y(), r.sensor.axis.z(),
                r.truth.angle_deg, r.truth.axis.x(), r.truth.axis.y(), r.truth.axis.z());
  return buf;
}

std::string markdown(const std::vector<TableRow>& rows) {
  std::ostringstream s;
  s << "| test | reg angle (deg) | reg axis | sensor angle (deg) | sensor axis | true angle (deg) "
       "| true axis | "
       "sensor−reg (deg) | axis gap sensor/reg (deg) |\n|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& r : rows) {
    char buf[512];
    std::snprintf(buf, sizeof buf,
                  "| %d | %.2f | (%.3f, %.3f, %.3f) | %.2f | (%.3f, %.3f, %.3f) | %.2f | (%.3f, "
                  "%.3f, %.3f) | %+.2f | "
                  "%.2f |\n",
                  r.test, r.reg.angle_deg, r.reg.axis.x(), r.reg.axis.y(), r.reg.axis.z(),
                  r.sensor.angle_deg, r.sensor.axis.x(), r.sensor.axis.y(), r.sensor.axis.z(),
                  r.truth.angle_deg, r.truth.axis.x(), r.truth.axis.y(), r.truth.axis.z(),
                  r.sensor.angle_deg - r.reg.angle_deg, axis_gap_deg(r.sensor.axis, r.reg.axis));
    s << buf;
  }
  return s.str();
}

recon::Gray8 axial(const recon::Image3& img, double hi) {
  return recon::render_slice(img, 2, img.n[2] / 2, 0.0, hi);
}

void write_panels(const std::string& path, const recon::Image3& i1, const recon::Image3& i2,
                  const recon::Image3& i3, const recon::Image3& d2, const recon::Image3& d3) {
  const double hi = image_max(i1);
  // d2, d3 are Fig 8's difference displays: 1 = 25 % of the initial image's maximum.
  recon::write_png(
      recon::tile({{axial(i1, hi), axial(i2, hi), axial(i3, hi), axial(d2, 1.0), axial(d3, 1.0)}}),
      path);
}

Eigen::Vector3d axis_of(const Eigen::Quaterniond& q) {
  const Eigen::Vector3d v = recon::rotation_vector(q);
  return v.norm() > 0 ? Eigen::Vector3d(v.normalized()) : Eigen::Vector3d::UnitX();
}

// frame_pairs.csv (PAIRS format: `pmcsim calibrate-frame` reads it) and frame_calibration.csv:
// per test, X fitted on the other tests (leave-one-out) and the test judged by it, before (X = I)
// and after. X conjugates B: its angle stays, only its axis turns (docs/frame-calibration.md).
void write_frame_calibration(Context& ctx, const std::vector<TableRow>& rows) {
  std::vector<recon::RotationPair> pairs;
  pairs.reserve(rows.size());
  for (const auto& r : rows) pairs.push_back({r.q_sensor, r.q_reg});
  recon::write_pairs(ctx.opt.out_dir + "/frame_pairs.csv", pairs);
  std::string csv =
      "test,fit_tests,frame_angle_deg,fit_residual_rms_deg,residual_before_deg,residual_after_deg,"
      "angle_gap_deg,axis_gap_before_deg,axis_gap_after_deg\n";
  double worst_residual = 0, worst_axis = 0, worst_before = 0;
  std::string skipped;
  int judged = 0;
  for (std::size_t k = 0; k < rows.size(); ++k) {
    std::vector<recon::RotationPair> others;
    std::string fit_tests;
    for (std::size_t j = 0; j < rows.size(); ++j)
      if (j != k) {
        others.push_back(pairs[j]);
        if (!fit_tests.empty()) fit_tests += ';';
        fit_tests += std::to_string(rows[j].test);
      }
    recon::FrameFit fit;
    try {
      fit = recon::fit_frame(others);
    } catch (const Error& e) {
      if (e.kind() != ErrorKind::kBadInput) throw;
      if (!skipped.empty()) skipped += "; ";
      skipped.append("test ").append(std::to_string(rows[k].test)).append(": ").append(e.what());
      continue;
    }
    const recon::RotationPair& p = pairs[k];
    const Eigen::Quaterniond calibrated = fit.x * p.sensor * fit.x.conjugate();
    const double before = recon::frame_residual_deg(Eigen::Quaterniond::Identity(), p);
    const double after = recon::frame_residual_deg(fit.x, p);
    const double axis_before = axis_gap_deg(axis_of(p.sensor), axis_of(p.reg));
    const double axis_after = axis_gap_deg(axis_of(calibrated), axis_of(p.reg));
    const double angle_gap =
        (recon::rotation_vector(p.sensor).norm() - recon::rotation_vector(p.reg).norm()) * 180.0 /
        M_PI;
    char buf[256];
    std::snprintf(buf, sizeof buf, "%d,%s,%.4f,%.4f,%.4f,%.4f,%+.4f,%.4f,%.4f\n", rows[k].test,
                  fit_tests.c_str(), recon::rotation_vector(fit.x).norm() * 180.0 / M_PI,
                  fit.rms_deg, before, after, angle_gap, axis_before, axis_after);
    csv += buf;
    worst_residual = std::max(worst_residual, after);
    worst_axis = std::max(worst_axis, axis_after);
    worst_before = std::max(worst_before, before);
    ++judged;
  }
  write_text_atomic(ctx.opt.out_dir + "/frame_calibration.csv", csv);
  char buf[64];
  if (judged > 0) {
    std::snprintf(buf, sizeof buf, "%.3f", worst_residual);
    ctx.summary["frame_loo_residual_max_deg"] = buf;
    std::snprintf(buf, sizeof buf, "%.3f", worst_axis);
    ctx.summary["frame_loo_axis_gap_max_deg"] = buf;
    std::snprintf(buf, sizeof buf, "%.3f", worst_before);
    ctx.summary["frame_residual_max_before_deg"] = buf;
  } else {
    const std::string why = "not computed: " + skipped;
    for (const char* key : {"frame_loo_residual_max_deg", "frame_loo_axis_gap_max_deg",
                            "frame_residual_max_before_deg"})
      ctx.summary[key] = why;
  }
  ctx.summary["frame_loo_tests"] = std::to_string(judged) + " of " + std::to_string(rows.size());
  // X fitted on every test: the file `--frame` loads.
  try {
    recon::write_frame(ctx.opt.out_dir + "/frame.txt", recon::fit_frame(pairs));
  } catch (const Error& e) {
    if (e.kind() != ErrorKind::kBadInput) throw;
  }
}

const char* const kImages[3] = {"initial", "corrected", "final"};

std::string scan_label(int test, int image) {
  return "fig8 test" + std::to_string(test) + " " + kImages[image];
}

}  // namespace

phantoms::Trajectory fig8_motion(const Context& ctx, const seqsim::Protocol& p, int test) {
  return phantoms::make_scenario("fig8-test" + std::to_string(test), p.scan_duration_s(),
                                 unsigned(ctx.opt.seed + test));
}

std::vector<PlannedScan> fig8_scans(const Context& ctx) {
  const seqsim::Protocol protocol = fig8_protocol(ctx.opt);
  std::vector<PlannedScan> out;
  for (int k : ctx.opt.fig8_tests) {
    const auto motion = fig8_motion(ctx, protocol, k);
    for (int i = 0; i < 3; ++i) {
      const phantoms::Trajectory m = i == 0   ? held_pose(motion, 0.0)
                                     : i == 2 ? held_pose(motion, protocol.scan_duration_s())
                                              : motion;
      // Every initial and corrected image on one fine grid (column 2 compares them; the initial
      // scans stay identical across tests where their plans are). The final image, held at a pose
      // rotated by up to 30°, is simulated with that pose baked into the phantom (seqsim's
      // bake_static_pose: a grid like the initial one, in another frame), so it keeps its own
      // (docs/reproduce.md).
      ScanSpec spec = base_spec(ctx, protocol, m, Correction::kTracker);
      spec.engine.accuracy.bake_static_pose = i == 2;
      // Each scan its own noise; the initial one also the noise floor's repeats.
      spec.noise_role = "fig8/test" + std::to_string(k) + "/" + kImages[i];
      spec.noise_repeats = i == 0 ? kNoiseRepeats : 0;
      out.push_back(
          {scan_label(k, i), spec, i == 2 ? std::string() : std::string("fig8 initial+corrected")});
    }
  }
  return out;
}

void run_fig8(Context& ctx) {
  const std::string dir = ctx.opt.out_dir + "/fig8";
  const std::string figs = ctx.opt.out_dir + "/figures";
  ensure_dir(dir);
  ensure_dir(figs);
  const seqsim::Protocol protocol = fig8_protocol(ctx.opt);
  const std::size_t n_tests = ctx.opt.fig8_tests.size();
  std::vector<TableRow> rows(n_tests);
  WorkerDrain drain{ctx};  // after `rows`: the tasks write into it
  for (std::size_t t = 0; t < n_tests; ++t) {
    const int k = ctx.opt.fig8_tests[t];
    const std::string name = "fig8-test" + std::to_string(k);
    const auto motion = fig8_motion(ctx, protocol, k);
    const std::string stem = dir + "/test" + std::to_string(k);
    auto img = std::make_shared<std::array<ScanResult, 3>>();
    for (int i = 0; i < 3; ++i) {
      (*img)[i] = ctx.scans->run(scan_label(k, i), ctx.phantom, [&](double f) {
        ctx.progress->partial(scan_label(k, i) + " scan", f * ctx.scans->units(scan_label(k, i)));
      });
      // The scan log here (the plot task reads it; tasks may run two at a time), the NIfTI by the
      // idle worker while the next scan runs (its gzip is serial).
      loop::write_scan_log(stem + "_" + kImages[i] + ".scanlog.csv", (*img)[i].log,
                           (*img)[i].summary);
      post_task(ctx, [img, i, stem] {
        recon::write_nifti((*img)[i].image, stem + "_" + kImages[i] + ".nii.gz");
      });
      ctx.progress->step(scan_label(k, i) + " scan", ctx.scans->units(scan_label(k, i)));
    }
    // Registrations, difference panels and the orientation plot overlap the next test's scans (on
    // the idle worker: one ITK work unit, so nothing of it runs outside that thread).
    const int reg_threads = ctx.worker ? 1 : std::max(1, ctx.opt.threads);
    post_task(ctx, [&ctx, &rows, t, k, img, motion, protocol, stem, name, figs, reg_threads] {
      recon::RegistrationSettings rigid;
      // Coil sum-of-squares shading and B1+ stay in the scanner frame while the object turns: plain
      // mean squares is pulled towards zero motion (docs/registration.md).
      rigid.intensity = recon::RegistrationIntensity::kFlatten;
      rigid.threads = reg_threads;
      const auto& im = *img;
      const auto reg3 = recon::register_images(im[0].image, im[2].image, rigid);
      recon::RegistrationSettings trans;
      trans.mode = recon::RegistrationMode::kTranslation;
      trans.threads = reg_threads;
      const auto reg2 = recon::register_images(im[0].image, im[1].image, trans);
      ctx.progress->step(name + " registrations", kRegistrationUnits);
      const auto diff2 = recon::difference_display(reg2.resampled, im[0].image);
      const auto diff3 = recon::difference_display(reg3.resampled, im[0].image);
      write_panels(figs + "/fig8_test" + std::to_string(k) + "_panels.png", im[0].image,
                   im[1].image, im[2].image, diff2, diff3);
      run_python(ctx, "plots.py",
                 {"scanlog", stem + "_corrected.scanlog.csv",
                  figs + "/fig8_test" + std::to_string(k) + "_orientation.png", "--title",
                  "Fig 8 test " + std::to_string(k) + ": per-TR orientation (corrected scan)"});
      TableRow row;
      row.test = k;
      const auto mask = comparison_mask(im[0]);
      row.corrected = compare_masked(reg2.resampled, im[0].image, mask);
      row.final_ = compare_masked(reg3.resampled, im[0].image, mask);
      row.floor = noise_floor(im[0], mask);
      row.reg = reg3.rotation;
      const auto& qr = reg3.rotation.quaternion_wxyz;
      row.q_reg = Eigen::Quaterniond(qr[0], qr[1], qr[2], qr[3]).normalized();
      row.q_sensor = final_window_rotation(im[1].log, motion, true).normalized();
      row.sensor = recon::axis_angle_of(row.q_sensor.toRotationMatrix());
      row.truth =
          recon::axis_angle_of((motion.at(protocol.scan_duration_s()).q_scanner_from_object *
                                motion.at(0.0).q_scanner_from_object.conjugate())
                                   .toRotationMatrix());
      rows[t] = row;
    });
  }
  if (ctx.worker) ctx.worker->wait();  // rethrows a task's failure
  double worst_angle_gap = 0, worst_axis_gap = 0;
  bool sensor_smaller = true;
  for (const auto& row : rows) {
    worst_angle_gap = std::max(worst_angle_gap, std::abs(row.sensor.angle_deg - row.reg.angle_deg));
    worst_axis_gap = std::max(worst_axis_gap, axis_gap_deg(row.sensor.axis, row.reg.axis));
    sensor_smaller = sensor_smaller && row.sensor.angle_deg < row.reg.angle_deg;
  }
  std::string csv =
      "test,reg_angle_deg,reg_axis_x,reg_axis_y,reg_axis_z,sensor_angle_deg,sensor_axis_x,sensor_"
      "axis_y,"
      "sensor_axis_z,true_angle_deg,true_axis_x,true_axis_y,true_axis_z\n";
  for (const auto& r : rows) csv += csv_row(r);
  write_text_atomic(ctx.opt.out_dir + "/table1.csv", csv);
  write_text_atomic(ctx.opt.out_dir + "/table1.md", markdown(rows));
  std::string metrics =
      "test,nrmse_corrected,ssim_corrected,nrmse_final,ssim_final,nrmse_noise_floor,"
      "nrmse_noise_floor_sd,ssim_noise_floor,ssim_noise_floor_sd\n";
  for (const auto& r : rows) metrics += metrics_row(r);
  write_text_atomic(ctx.opt.out_dir + "/fig8_metrics.csv", metrics);
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.2f", worst_angle_gap);
  ctx.summary["max_sensor_reg_angle_gap_deg"] = buf;
  ctx.summary["abstract_angle_gap_deg"] = buf;
  std::snprintf(buf, sizeof buf, "%.2f", worst_axis_gap);
  ctx.summary["axis_offset_deg"] = buf;
  ctx.summary["sensor_smaller_all_tests"] = sensor_smaller ? "yes" : "no";
  write_frame_calibration(ctx, rows);
}

}  // namespace pmc::experiments
