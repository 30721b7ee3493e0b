// Ablation: Table I's sensor rotation rerun with each device imperfection alone (and all off, and
// all on), against the true rotation, to show which of them make the sensor deviate. Then the
// sensitivity of the same comparison to the one fitted device parameter, the mount compliance
// fraction (every imperfection on, the fraction at 0, ½, 1 and 2 times its default).
#include <cstdio>
#include <functional>
#include <iterator>
#include <mutex>
#include <thread>
#include <utility>

#include "pmc/recon/register.hpp"
#include "reproduce.hpp"

namespace pmc::experiments {

namespace {

struct Imperfection {
  const char* name;
  std::function<void(board::BoardConfig&)> enable;  // applied to the all-off board
};

std::vector<Imperfection> imperfections() {
  using B = board::BoardConfig;
  return {
      {"none", [](B&) {}},
      {"accel_noise", [](B& b) { b.accel.noise = true; }},
      {"accel_affine", [](B& b) { b.accel.affine = true; }},
      {"accel_kinematic", [](B& b) { b.accel.kinematic = true; }},
      {"quantisation",
       [](B& b) { b.accel.quantisation = b.gyro.quantisation = b.mag.quantisation = true; }},
      {"imu_lpf_delay", [](B& b) { b.accel.lpf_delay = b.gyro.lpf_delay = true; }},
      {"gyro_noise", [](B& b) { b.gyro.noise = true; }},
      {"gyro_turn_on_bias", [](B& b) { b.gyro.turn_on_bias = true; }},
      {"gyro_bias_instability", [](B& b) { b.gyro.bias_instability = true; }},
      {"gyro_orientation_bias", [](B& b) { b.gyro.orientation_bias = true; }},
      {"gyro_scale_cross", [](B& b) { b.gyro.scale_cross = true; }},
      {"mag_noise", [](B& b) { b.mag.noise = true; }},
      {"mag_affine", [](B& b) { b.mag.affine = true; }},
      {"mag_gradient_field", [](B& b) { b.mag.gradient_field = true; }},
      {"sensor_misalignment", [](B& b) { b.mech.misalignment = true; }},
      {"clock_error", [](B& b) { b.mech.clock_error = true; }},
      {"mount_creep", [](B& b) { b.mech.creep = true; }},
      {"mount_compliance", [](B& b) { b.mech.compliance = true; }},
      {"vibration", [](B& b) { b.mech.vibration = true; }},
      {"scanner_tilts", [](B& b) { b.mech.scanner_tilts = true; }},
  };
}

struct Job {
  std::string name;  // ablation: the imperfection; sweep: the scale of the compliance fraction
  int test = 0;
  ScanSpec spec;
  std::string line;  // result
};

std::string run_job(const Job& job, const seqsim::Protocol& protocol) {
  const phantoms::Phantom none;  // physics off: the phantom is not used
  const ScanResult r = run_scan(job.spec, none);
  const auto sensor =
      recon::axis_angle_of(final_window_rotation(r.log, job.spec.motion, true).toRotationMatrix());
  const auto truth =
      recon::axis_angle_of((job.spec.motion.at(protocol.scan_duration_s()).q_scanner_from_object *
                            job.spec.motion.at(0.0).q_scanner_from_object.conjugate())
                               .toRotationMatrix());
  const double axis_err =
      std::acos(std::clamp(sensor.axis.dot(truth.axis), -1.0, 1.0)) * 180.0 / M_PI;
  char buf[256];
  std::snprintf(buf, sizeof buf, "%s,%d,%.4f,%.4f,%+.4f,%.3f,%.4f\n", job.name.c_str(), job.test,
                sensor.angle_deg, truth.angle_deg, sensor.angle_deg - truth.angle_deg, axis_err,
                r.summary.err_rms_deg);
  return buf;
}

// The compliance sweep's scales of the default fraction (label, scale): one "x" label per CSV row.
constexpr std::pair<const char*, double> kComplianceScales[] = {
    {"x0", 0.0}, {"x0.5", 0.5}, {"x1", 1.0}, {"x2", 2.0}};
static_assert(std::size(kComplianceScales) * 5 == kComplianceSweepJobs);

std::string fmt_fraction(double f) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4f", f);
  return buf;
}

}  // namespace

void run_ablation(Context& ctx) {
  const seqsim::Protocol protocol = fig8_protocol(ctx.opt);
  std::vector<Job> jobs;
  auto list = imperfections();
  list.push_back({"all", nullptr});
  for (const auto& imp : list) {
    for (int k = 0; k < 5; ++k) {
      const auto motion = phantoms::make_scenario(
          "fig8-test" + std::to_string(k), protocol.scan_duration_s(), unsigned(ctx.opt.seed + k));
      Job j;
      j.name = imp.name;
      j.test = k;
      j.spec = base_spec(ctx, protocol, motion, Correction::kTracker);
      j.spec.physics = false;
      if (imp.enable) {
        j.spec.imperfections = board::Imperfections::kNone;
        auto enable = imp.enable;
        j.spec.tweak_device = [enable](board::DeviceConfig& c) { enable(c.board); };
      }
      jobs.push_back(std::move(j));
    }
  }
  // The sweep: the default device (every imperfection on) with the compliance fraction scaled.
  const std::size_t n_ablation = jobs.size();
  const double fraction = board::BoardConfig{}.mech.compliance_fraction;
  for (const auto& [label, scale] : kComplianceScales) {
    for (int k = 0; k < 5; ++k) {
      const auto motion = phantoms::make_scenario(
          "fig8-test" + std::to_string(k), protocol.scan_duration_s(), unsigned(ctx.opt.seed + k));
      Job j;
      j.name = std::string(label) + "," + fmt_fraction(scale * fraction);
      j.test = k;
      j.spec = base_spec(ctx, protocol, motion, Correction::kTracker);
      j.spec.physics = false;
      const double f = scale * fraction;
      j.spec.tweak_device = [f](board::DeviceConfig& c) { c.board.mech.compliance_fraction = f; };
      jobs.push_back(std::move(j));
    }
  }
  const int threads = std::max(1, ctx.opt.threads);
  std::size_t next = 0;
  std::mutex m;
  std::vector<std::thread> pool;
  pool.reserve(std::size_t(threads));
  for (int t = 0; t < threads; ++t)
    pool.emplace_back([&] {
      for (;;) {
        std::size_t i;
        {
          std::lock_guard<std::mutex> lock(m);
          if (next >= jobs.size()) return;
          i = next++;
        }
        jobs[i].line = run_job(jobs[i], protocol);
        std::lock_guard<std::mutex> lock(m);
        const std::string what =
            i < n_ablation ? "ablation " + jobs[i].name
                           : "compliance " + jobs[i].name.substr(0, jobs[i].name.find(','));
        ctx.progress->step(what + " test " + std::to_string(jobs[i].test), ctx.ablation_job_units);
      }
    });
  for (auto& t : pool) t.join();
  std::string csv =
      "imperfection,test,sensor_angle_deg,true_angle_deg,angle_err_deg,axis_err_deg,err_rms_deg\n";
  for (std::size_t i = 0; i < n_ablation; ++i) csv += jobs[i].line;
  write_text_atomic(ctx.opt.out_dir + "/ablation.csv", csv);
  std::string sweep =
      "scale,compliance_fraction,test,sensor_angle_deg,true_angle_deg,angle_err_deg,axis_err_deg,"
      "err_rms_deg\n";
  for (std::size_t i = n_ablation; i < jobs.size(); ++i) sweep += jobs[i].line;
  write_text_atomic(ctx.opt.out_dir + "/compliance_sweep.csv", sweep);
  ensure_dir(ctx.opt.out_dir + "/figures");
  run_python(
      ctx, "plots.py",
      {"ablation", ctx.opt.out_dir + "/ablation.csv", ctx.opt.out_dir + "/figures/ablation.png"});
}

}  // namespace pmc::experiments
