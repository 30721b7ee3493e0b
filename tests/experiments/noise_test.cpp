// Independent noise per scan (docs/reproduce.md, "Noise"): every scan of a comparison draws its own
// noise from noise_seed_for(seed, role), the reuse of a noiseless k-space keeps the draws apart,
// and the background of a difference image has the spread two independent draws give.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "experiments/experiment.hpp"
#include "experiments/scan_runner.hpp"
#include "pmc/phantoms/motion.hpp"
#include "pmc/recon/kspace.hpp"

using namespace pmc;
using namespace pmc::experiments;

namespace {

ScanSpec spec_of(const phantoms::Trajectory& motion, Correction c, const std::string& role,
                 int coils) {
  ScanSpec s;
  s.protocol = seqsim::preset_protocol("quick");
  s.motion = motion;
  s.correction = c;
  s.seed = 3;
  s.engine.physics.effects = seqsim::Effects::parse(coils > 1 ? "coils,noise" : "noise");
  s.engine.physics.n_coils = coils;
  // Coarse time nodes: the pose dependence of the coils is not what is measured here.
  s.engine.accuracy.node_rotation_deg = 12, s.engine.accuracy.node_translation_mm = 4.8;
  s.engine.accuracy.node_tolerance_deg = 2, s.engine.accuracy.node_tolerance_mm = 0.8;
  s.noise_role = role;
  return s;
}

phantoms::Trajectory still(double duration_s) {
  const auto m = phantoms::make_scenario("fig9-mild", duration_s, 1);
  return held_pose(m, 0.0);
}

// SD of a chi-distributed magnitude with k degrees of freedom (unit SD per Gaussian component):
// E[chi_k] = √2·Γ((k+1)/2)/Γ(k/2), Var = k − E².
double chi_sd(int k) {
  const double mu = std::sqrt(2.0) * std::exp(std::lgamma((k + 1) / 2.0) - std::lgamma(k / 2.0));
  return std::sqrt(k - mu * mu);
}

}  // namespace

// Stationary and truth-corrected scans of the quick protocol with 4 coils and their own noise:
// outside the object both noiseless images are zero, so there each sum-of-squares magnitude is
// σ·chi_{2N} (N = 4 coils, σ the per-component image noise SD) and stationary − corrected has SD
// √2·SD(chi_2N)·σ. σ from first principles: the recon's unnormalised inverse DFT sums Nk =
// nro·ny·nz samples of complex noise E|n|² = noise_sd², then scales by 1/(Nk·voxel volume) (recon's
// image_scale), so E|n_img|² = noise_sd²·Nk·scale² per channel, σ² = that / 2.
TEST(Noise, BackgroundOfStationaryMinusCorrectedHasTwoIndependentDrawsSpread) {
  constexpr int kCoils = 4;
  const seqsim::Protocol p = seqsim::preset_protocol("quick");
  const phantoms::Phantom ph = phantoms::make_phantom("pineapple");
  const auto motion = phantoms::make_scenario("fig9-mild", p.scan_duration_s(), 1);
  ScanSpec ss = spec_of(held_pose(motion, 0.0), Correction::kTruth, "test/stationary", kCoils);
  ScanSpec sc = spec_of(motion, Correction::kTruth, "test/corrected", kCoils);
  ss.noise_repeats = sc.noise_repeats = 1;  // the noiseless images, to find the background
  ScanResult st = run_tr_loop(ss), co = run_tr_loop(sc);
  run_physics(st, ss, ph);
  run_physics(co, sc, ph);
  const recon::KSpace rk = to_recon_kspace(st.plan, st.kspace);
  const double nk = double(rk.nro) * rk.ny * rk.nz;
  const Eigen::Vector3d vox = rk.voxel_mm();
  const double scale = 1.0 / (nk * vox.x() * vox.y() * vox.z());
  const double sigma = st.kspace.noise_sd * std::sqrt(nk) * scale / std::sqrt(2.0);
  ASSERT_GT(sigma, 0);
  ASSERT_EQ(co.kspace.noise_sd, st.kspace.noise_sd);
  const double expected = std::sqrt(2.0) * chi_sd(2 * kCoils) * sigma;
  // Background: both noiseless images below 1e-3 of the noiseless stationary maximum.
  float peak = 0;
  for (float v : st.noiseless.data) peak = std::max(peak, v);
  double s1 = 0, s2 = 0;
  size_t n = 0;
  for (size_t i = 0; i < st.image.data.size(); ++i) {
    if (st.noiseless.data[i] > 1e-3f * peak || co.noiseless.data[i] > 1e-3f * peak) continue;
    const double d = double(st.image.data[i]) - double(co.image.data[i]);
    s1 += d, s2 += d * d, ++n;
  }
  ASSERT_GT(n, 5000u);
  const double sd = std::sqrt(s2 / double(n) - (s1 / double(n)) * (s1 / double(n)));
  std::printf(
      "background SD of stationary - corrected: %.4g, expected sqrt(2)*SD(chi_%d)*sigma = "
      "%.4g (ratio %.3f, %zu voxels; same draw would give 0)\n",
      sd, 2 * kCoils, expected, sd / expected, n);
  EXPECT_NEAR(sd / expected, 1.0, 0.2);
}

// Same seed and role: the same bytes; another role: another draw of the same noiseless k-space;
// neither the role nor EnginePhysics::noise_seed enters the reuse fingerprint, and a reused scan
// adds its own draw to the source's noiseless k-space.
TEST(Noise, RolesGiveOwnDrawsAndDoNotChangeTheReuseFingerprint) {
  const seqsim::Protocol p = seqsim::preset_protocol("quick");
  const phantoms::Phantom ph = phantoms::make_phantom("pineapple");
  const auto m = still(p.scan_duration_s());
  ScanSpec a = spec_of(m, Correction::kTruth, "x/a", 1),
           b = spec_of(m, Correction::kTruth, "x/b", 1);
  a.noise_repeats = b.noise_repeats = 1;
  ScanResult ra = run_scan(a, ph), ra2 = run_scan(a, ph), rb = run_scan(b, ph);
  EXPECT_EQ(ra.image.data, ra2.image.data);
  EXPECT_EQ(ra.kspace.data, ra2.kspace.data);
  EXPECT_NE(ra.image.data, rb.image.data);
  EXPECT_EQ(ra.noiseless.data, rb.noiseless.data);
  EXPECT_NE(ra.noise_repeats.at(0).data, ra.image.data);
  EXPECT_NE(ra.noise_repeats.at(0).data, rb.noise_repeats.at(0).data);
  ScanSpec c = a;
  c.engine.physics.noise_seed = 99;
  EXPECT_EQ(physics_fingerprint(ra, a), physics_fingerprint(rb, b));
  EXPECT_EQ(physics_fingerprint(ra, a), physics_fingerprint(ra, c));

  ScanRunner runner;
  runner.prepare({{"first", a}, {"second", b}}, ph);
  ASSERT_EQ(runner.records().at(1).reuse_of, 0);
  const ScanResult r1 = runner.run("first", ph), r2 = runner.run("second", ph);
  EXPECT_EQ(r1.image.data, ra.image.data);
  EXPECT_EQ(r2.image.data, rb.image.data);  // the reuse draws b's noise, not a's
  EXPECT_EQ(r2.noiseless.data, ra.noiseless.data);
}
