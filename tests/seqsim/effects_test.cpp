// Effects at production settings against direct summation on the same fine object (exact pose
// per line, exact time per sample, exact coil fields); Ernst contrast; SNR calibration.
#include <gtest/gtest.h>

#include <algorithm>

#include "direct_util.hpp"
#include "pmc/phantoms/phantom.hpp"
#include "pmc/seqsim/fine_object.hpp"

using namespace pmc;
using namespace pmc::seqsim;

using seqsim_test::direct_reference;
using seqsim_test::tiny;
using seqsim_test::versus;

TEST(Effects, B0AgainstDirectSummation) {
  ScanPlan plan = plan_fixed(tiny(), {}, Eigen::Matrix3d::Identity());
  const Eigen::Quaterniond q(
      Eigen::AngleAxisd(5 * M_PI / 180, Eigen::Vector3d(0, 1, 1).normalized()));
  for (auto& l : plan.lines) l.pose.q_scanner_from_object = q;  // a pose-dependent field
  const phantoms::Phantom ph = phantoms::make_phantom("pineapple");
  EngineOptions o;
  o.physics.effects = Effects::parse("b0,t2star");
  o.accuracy.max_spacing_mm = 3;
  const KSpace ref =
      direct_reference(plan, ph, o);  // exact time per sample: independent of segments
  for (int segs : {2, 4, 8}) {
    o.accuracy.readout_segments = segs;
    const auto e = versus(ref, plan, ph, o);
    std::printf("b0+t2star, %d readout segments: normwise %.2e, max %.2e\n", segs, e.norm, e.max);
    if (segs == EngineOptions{}.accuracy.readout_segments) {
      EXPECT_LE(e.norm, 1e-2);
    }
  }
}

TEST(Effects, B0ImagePhaseErrorSmallIn99PercentOfObjectVoxels) {
  const ScanPlan plan = plan_fixed(tiny(), {}, Eigen::Matrix3d::Identity());
  const phantoms::Phantom ph = phantoms::make_phantom("pineapple");
  EngineOptions o;
  o.physics.effects = Effects::parse("b0");
  o.accuracy.max_spacing_mm = 3;
  const auto scanner = phantoms::ScannerGeometry::defaults(1);
  const KSpace prod = simulate(plan, ph, scanner, o);
  FineObject obj = build_fine_object(plan, ph, o, choose_fine_grid(plan, ph, o));
  VoxelPhysics exact(obj, ph, scanner, plan.protocol, o.physics.effects, 1, plan.centre_mm, 0.0, 2);
  obj.df_ref_hz = mean_object_field_hz(obj, exact.frame({}).b_object, scanner.larmor_hz_per_ppm());
  const KSpace ref = simulate_direct(plan, exact, 2);
  const auto a = recon::reconstruct_coils(seqsim_test::to_recon(plan, prod))[0].data;
  const auto b = recon::reconstruct_coils(seqsim_test::to_recon(plan, ref))[0].data;
  float peak = 0;
  for (auto v : b) peak = std::max(peak, std::abs(v));
  std::vector<double> err;
  for (size_t i = 0; i < b.size(); ++i)
    if (std::abs(b[i]) > 0.2f * peak) err.push_back(std::abs(std::arg(a[i] * std::conj(b[i]))));
  ASSERT_GT(err.size(), 100u);
  std::sort(err.begin(), err.end());
  const double p99 = err[size_t(0.99 * double(err.size()))];
  std::printf("b0 image phase error: p99 %.3f rad over %zu object voxels\n", p99, err.size());
  EXPECT_LE(p99, 0.1);
}

TEST(Effects, ErnstSignalOfAUniformSphereAgainstFlipAngle) {
  const phantoms::Phantom ph = phantoms::make_phantom("sphere");
  const phantoms::Tissue& gel = ph.tissues[1];
  for (double flip : {3.0, 8.0, 15.0, 30.0}) {
    Protocol p = tiny();
    p.matrix = {32, 32, 16};
    p.voxel_mm = {6, 5, 8};
    p.flip_deg = flip;
    const ScanPlan plan = plan_fixed(p, {}, Eigen::Matrix3d::Identity());
    EngineOptions o;
    o.physics.effects = Effects::none();
    const auto img =
        seqsim_test::sos_image(plan, simulate(plan, ph, phantoms::ScannerGeometry::defaults(1), o));
    double sum = 0;
    int n = 0;
    for (int k = 6; k <= 10; ++k)
      for (int j = 14; j <= 18; ++j)
        for (int i = 14; i <= 18; ++i, ++n) sum += double(img[size_t(i + 32 * (j + 32 * k))]);
    const double a = flip * M_PI / 180, e1 = std::exp(-p.tr_ms / gel.t1_ms);
    const double theory = gel.pd * std::sin(a) * (1 - e1) / (1 - std::cos(a) * e1) *
                          std::exp(-p.te_ms / gel.t2star_ms);
    std::printf("Ernst flip %.0f deg: image %.5f theory %.5f\n", flip, sum / n, theory);
    EXPECT_NEAR(sum / n / theory, 1.0, 0.01);
  }
}

TEST(Effects, MeasuredSnrWithinTenPercentOfRequested) {
  const Protocol p = preset_protocol("quick");
  const ScanPlan plan = plan_fixed(p, {}, Eigen::Matrix3d::Identity());
  const phantoms::Phantom ph = phantoms::make_phantom("pineapple");
  const auto scanner = phantoms::ScannerGeometry::defaults(8);
  EngineOptions o;
  o.physics.effects = Effects::parse("coils");
  o.physics.n_coils = 8;
  o.physics.snr = 25;
  const auto clean = seqsim_test::sos_image(plan, simulate(plan, ph, scanner, o));
  o.physics.effects.noise = true;
  o.physics.seed = 1;
  const auto n1 = seqsim_test::sos_image(plan, simulate(plan, ph, scanner, o));
  o.physics.seed = 2;
  const auto n2 = seqsim_test::sos_image(plan, simulate(plan, ph, scanner, o));
  const auto geom = recon::reconstruct_sos(seqsim_test::to_recon(
      plan, KSpace{p.n_lines(), 1, p.n_readout(),
                   std::vector<std::complex<float>>(size_t(p.n_lines() * p.n_readout())), 0,
                   p.n_lines()}));
  phantoms::Grid3 g;
  g.n = geom.n;
  g.spacing_mm = geom.spacing_mm;
  g.origin_mm = geom.origin_mm;
  g.direction = geom.direction;
  const auto labels = phantoms::rasterize_labels(ph, g);
  const int flesh = ph.label_of("flesh");
  double s = 0, d2 = 0, dm = 0;
  size_t n = 0;
  for (size_t i = 0; i < labels.size(); ++i)
    if (labels[i] == flesh) {
      s += double(clean[i]);
      const double d = double(n1[i]) - double(n2[i]);
      dm += d;
      d2 += d * d;
      ++n;
    }
  ASSERT_GT(n, 1000u);
  const double mean = s / double(n), var = d2 / double(n) - (dm / double(n)) * (dm / double(n));
  const double snr = mean / std::sqrt(var / 2);
  std::printf("SNR requested 25, measured %.2f (%zu flesh voxels)\n", snr, n);
  EXPECT_NEAR(snr / 25, 1.0, 0.10);
  // Same seed, same samples (determinism).
  o.physics.seed = 2;
  EXPECT_EQ(seqsim_test::sos_image(plan, simulate(plan, ph, scanner, o)), n2);
}
