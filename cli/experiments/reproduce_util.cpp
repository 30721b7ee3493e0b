// GCC 12 reports a false -Wrestrict inside <char_traits> for std::string concatenation (GCC bug
// 105329).
#pragma GCC diagnostic ignored "-Wrestrict"
#include <fcntl.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iostream>

#include "pmc/core/error.hpp"
#include "pmc/recon/compare.hpp"
#include "reproduce.hpp"

namespace pmc::experiments {

Progress::Progress(double total_units)
    : total_(total_units), start_(std::chrono::steady_clock::now()) {}

double Progress::elapsed_s() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

void Progress::step(const std::string& stage, double units) {
  std::lock_guard<std::mutex> lock(mu_);
  done_ += units;
  last_partial_s_ = elapsed_s();
  print(stage, done_);
}

void Progress::partial(const std::string& stage, double units) {
  std::lock_guard<std::mutex> lock(mu_);
  if (elapsed_s() - last_partial_s_ < 10) return;
  last_partial_s_ = elapsed_s();
  print(stage, done_ + units);
}

void Progress::print(const std::string& stage, double done) const {
  const double frac = total_ > 0 ? std::min(1.0, done / total_) : 1.0;
  const double el = elapsed_s();
  const double left = frac > 0 ? el * (1 - frac) / frac : 0;
  std::fprintf(stderr, "[%5.1f%%] %-44s elapsed %6.1f s, ~%5.0f s left\n", 100 * frac,
               stage.c_str(), el, left);
  std::fflush(stderr);
}

seqsim::Protocol fig8_protocol(const ReproduceOptions& o) {
  return seqsim::preset_protocol(o.quick ? "quick" : "fig8");
}
seqsim::Protocol fig9_protocol(const ReproduceOptions& o) {
  return seqsim::preset_protocol(o.quick ? "quick" : "fig9");
}

std::vector<unsigned char> comparison_mask(const ScanResult& reference) {
  return recon::object_mask(reference.noiseless.size() ? reference.noiseless : reference.image);
}

MaskedMetrics compare_masked(const recon::Image3& a, const recon::Image3& ref,
                             const std::vector<unsigned char>& mask) {
  return {recon::nrmse(a, ref, mask), recon::ssim(a, ref, mask)};
}

NoiseFloor noise_floor(const ScanResult& reference, const std::vector<unsigned char>& mask) {
  NoiseFloor f;
  std::vector<MaskedMetrics> m;
  for (const recon::Image3& rep : reference.noise_repeats)
    m.push_back(compare_masked(rep, reference.image, mask));
  f.draws = int(m.size());
  if (m.empty()) return f;
  for (const auto& x : m)
    f.nrmse += x.nrmse / double(m.size()), f.ssim += x.ssim / double(m.size());
  if (m.size() > 1) {
    for (const auto& x : m)
      f.nrmse_sd += (x.nrmse - f.nrmse) * (x.nrmse - f.nrmse),
          f.ssim_sd += (x.ssim - f.ssim) * (x.ssim - f.ssim);
    f.nrmse_sd = std::sqrt(f.nrmse_sd / double(m.size() - 1));
    f.ssim_sd = std::sqrt(f.ssim_sd / double(m.size() - 1));
  }
  return f;
}

ScanSpec base_spec(const Context& ctx, const seqsim::Protocol& p,
                   const phantoms::Trajectory& motion, Correction c) {
  ScanSpec s;
  s.protocol = p;
  s.motion = motion;
  s.correction = c;
  if (c == Correction::kTracker) s.frame = ctx.opt.frame;
  s.seed = ctx.opt.seed;
  s.engine.resources.threads = ctx.opt.threads;
  // Scanner-frame effects are evaluated at time nodes and every node repeats the fill and FFT of
  // all basis grids, so continuous motion is paid per node: coarser nodes than the engine's
  // accuracy default (2° spacing, 0.1° tolerance, coils ≤ 1e-3) keep whole experiments affordable —
  // 4° and 0.4° give coils ≈ 6.5e-4 on a sweep and 2.8e-3 on an oscillation (docs/engine.md), far
  // below the differences Figs 8–9 show.
  if (ctx.opt.quick) {
    // CI-sized: only the pose-independent effects, so every scan is one time node.
    s.engine.physics.effects = seqsim::Effects::parse("noise,t2star");
    s.engine.physics.n_coils = 1;
  }
  const ReproduceOptions& o = ctx.opt;
  if (o.effects) s.engine.physics.effects = seqsim::Effects::parse(*o.effects);
  if (o.coils) s.engine.physics.n_coils = *o.coils;
  if (o.readout_segments) s.engine.accuracy.readout_segments = *o.readout_segments;
  if (o.query_delays) s.tracker.delay.recorded = o.query_delays;
  set_nodes(s.engine, {o.node_spacing_deg.value_or(kNodes.spacing_deg),
                       o.node_tolerance_deg.value_or(kNodes.tolerance_deg)});
  return s;
}

void set_nodes(seqsim::EngineOptions& e, NodeSetting n) {
  e.accuracy.node_rotation_deg = n.spacing_deg,
  e.accuracy.node_translation_mm = 0.4 * n.spacing_deg;
  e.accuracy.node_tolerance_deg = n.tolerance_deg,
  e.accuracy.node_tolerance_mm = 0.4 * n.tolerance_deg;
}

void ensure_dir(const std::string& path) {
  for (std::size_t i = 1; i <= path.size(); ++i) {
    if (i < path.size() && path[i] != '/') continue;
    const std::string prefix = path.substr(0, i);
    if (::mkdir(prefix.c_str(), 0755) != 0 && errno != EEXIST)
      throw runtime_failure("reproduce: cannot create directory " + prefix);
  }
}

float image_max(const recon::Image3& img) {
  float m = 0;
  for (float v : img.data) m = std::max(m, v);
  return m;
}

void write_text_atomic(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".partial";
  {
    std::ofstream f(tmp);
    f << text;
    f.flush();
    if (!f) throw runtime_failure("reproduce: cannot write " + tmp);
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0)
    throw runtime_failure("reproduce: cannot rename " + tmp);
}

namespace {
std::string shell_quote(const std::string& s) {
  std::string q(1, '\'');
  for (char c : s) {
    if (c == '\'')
      q.append("'\\''");
    else
      q.push_back(c);
  }
  q.push_back('\'');
  return q;
}
}  // namespace

void run_python(const Context& ctx, const std::string& script,
                const std::vector<std::string>& args) {
  // posix_spawn, not std::system: system() ignores SIGINT in the whole process while it waits, and
  // plots run on the idle worker while the main thread scans.
  std::vector<std::string> argv_s{ctx.opt.python, ctx.opt.scripts_dir + "/" + script};
  argv_s.insert(argv_s.end(), args.begin(), args.end());
  std::vector<char*> argv;
  argv.reserve(argv_s.size() + 1);
  for (auto& a : argv_s) argv.push_back(a.data());
  argv.push_back(nullptr);
  std::string cmd;
  for (const auto& a : argv_s) cmd += (cmd.empty() ? "" : " ") + shell_quote(a);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
  pid_t pid = 0;
  const int err =
      posix_spawnp(&pid, argv[0], &fa, nullptr, argv.data(), environ);  // PATH, as the shell did
  posix_spawn_file_actions_destroy(&fa);
  if (err != 0)
    throw runtime_failure("reproduce: cannot start the plotting interpreter (" + cmd +
                          "): " + std::strerror(err));
  int status = 0;
  while (waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR)
      throw runtime_failure("reproduce: waiting for plotting failed (" + cmd + ")");
  }
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0)
    throw runtime_failure("reproduce: plotting failed (" + cmd + ")");
}

void post_task(Context& ctx, std::function<void()> task) {
  if (ctx.worker)
    ctx.worker->post(std::move(task));
  else
    task();
}

WorkerDrain::~WorkerDrain() {
  if (!ctx.worker) return;
  try {
    ctx.worker->wait();
  } catch (...) {
    // The scope is being left by another exception, or the caller waited already.
  }
}

Eigen::Quaterniond final_window_rotation(const std::vector<loop::ScanLogRow>& log,
                                         const phantoms::Trajectory& truth, bool applied) {
  // The window starts 0.5 s after the truth last turned faster than 0.5 deg/s (tremor excluded).
  double t_settle = log.front().t_echo_s;
  const double dt = 5e-3;
  for (const auto& r : log) {
    const double rate = loop::angle_between_deg(truth.at(r.t_echo_s + dt).q_scanner_from_object,
                                                truth.at(r.t_echo_s - dt).q_scanner_from_object) /
                        (2 * dt);
    if (rate > 0.5) t_settle = r.t_echo_s;
  }
  t_settle += 0.5;
  std::size_t first = log.size();
  for (std::size_t i = 0; i < log.size(); ++i)
    if (log[i].t_echo_s >= t_settle) {
      first = i;
      break;
    }
  if (log.size() - first < 10) first = log.size() - std::max<std::size_t>(1, log.size() / 10);
  Eigen::Vector4d sum = Eigen::Vector4d::Zero();
  Eigen::Quaterniond ref = applied ? log[first].applied : log[first].ideal;
  for (std::size_t i = first; i < log.size(); ++i) {
    Eigen::Quaterniond q = applied ? log[i].applied : log[i].ideal;
    if (q.dot(ref) < 0) q.coeffs() *= -1;
    sum += q.coeffs();
  }
  Eigen::Quaterniond mean;
  mean.coeffs() = sum.normalized();
  return mean;
}

}  // namespace pmc::experiments
