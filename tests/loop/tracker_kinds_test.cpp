// The tracker kinds through the virtual closed loop (docs/trackers.md): an optical tracker's 6-DOF
// poses and a navigator's, through pose packets, the real parser, store and protocol version 2,
// into G and the FOV shift, on fig9-moderate with its off-isocentre pivot — judged against the
// 6-DOF truth-corrected scan, so that the scanner-fixed physics no tracker removes does not count.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "experiments/experiment.hpp"
#include "loop_util.hpp"

namespace pmc::experiments {
namespace {

using loop_test::fig9_timing_protocol;
using loop_test::nrmse;

ScanSpec spec(const seqsim::Protocol& p, const phantoms::Trajectory& m, Correction c,
              const char* effects, const std::string& role) {
  ScanSpec s;
  s.protocol = p;
  s.motion = m;
  s.correction = c;
  s.engine.physics.effects = seqsim::Effects::parse(effects);
  s.engine.physics.n_coils = 2;
  s.engine.resources.threads = 2;
  s.seed = 3;
  s.noise_role = role;  // every scan its own noise draw
  s.noise_repeats = 1;  // and a second one, so the noiseless image is kept
  return s;
}

ScanSpec kind(ScanSpec s, board::TrackerKind k, int dof) {
  s.kind = k;
  s.dof = dof;
  return s;
}

// Effects off (the scene is the object alone): 6-DOF truth is the stationary scan; the optical
// tracker at 6 DOF corrects the pivot's translation that 3 DOF leaves, and beats no correction by
// far more than 5×; the navigator, 2 poses a second and 100 ms late, still corrects.
TEST(TrackerKinds, OpticalAndNavigatorSixDofOnFig9ModerateWithItsPivot) {
  const seqsim::Protocol p = fig9_timing_protocol();
  const auto motion = phantoms::make_scenario("fig9-moderate", p.scan_duration_s(), 1);
  ASSERT_GT(motion.centre_mm().norm(), 3.0);  // the scenario's pivot, off the isocentre
  const auto phantom = phantoms::make_phantom("pineapple");
  const char* fx = "none";
  const auto still = run_scan(spec(p, held_pose(motion, 0.0), Correction::kNone, fx, "s"), phantom);
  auto truth6 = spec(p, motion, Correction::kTruth, fx, "t6");
  truth6.dof = 6;
  const auto t6 = run_scan(truth6, phantom);
  const auto o6 = run_scan(
      kind(spec(p, motion, Correction::kTracker, fx, "o6"), board::TrackerKind::kOptical, 6),
      phantom);
  const auto o3 = run_scan(
      kind(spec(p, motion, Correction::kTracker, fx, "o3"), board::TrackerKind::kOptical, 3),
      phantom);
  const auto n6 = run_scan(
      kind(spec(p, motion, Correction::kTracker, fx, "n6"), board::TrackerKind::kNavigator, 6),
      phantom);
  const auto none = run_scan(spec(p, motion, Correction::kNone, fx, "n"), phantom);
  const double e_t6 = nrmse(t6.image, still.image), e_o6 = nrmse(o6.image, still.image),
               e_o3 = nrmse(o3.image, still.image), e_n6 = nrmse(n6.image, still.image),
               e_none = nrmse(none.image, still.image);
  std::printf(
      "fig9-moderate, effects off, NRMSE vs stationary: truth-6 %.2e, optical-6 %.4f (t_err_rms "
      "%.3f mm, err_rms %.3f deg), optical-3 %.4f, navigator-6 %.4f (%.3f deg), none %.4f\n",
      e_t6, e_o6, o6.summary.t_err_rms_mm, o6.summary.err_rms_deg, e_o3, e_n6,
      n6.summary.err_rms_deg, e_none);
  EXPECT_LE(e_t6, 1e-3);  // nothing but the noise draws differs (each scan its own)
  EXPECT_LE(e_o6, e_none / 5);
  EXPECT_LT(e_o6, e_o3);
  EXPECT_LT(e_n6, e_none);
  EXPECT_LT(o6.summary.t_err_rms_mm, o3.summary.t_err_rms_mm / 2);
  ASSERT_TRUE(o6.counters.has_value());
  EXPECT_GT(o6.counters->good, 3000u);  // 80 Hz over the scan and its lead
}

// The scans of a comparison on one fine grid (seqsim::common_grid, as `reproduce` does): the B0
// model depends on the grid (docs/reproduce.md), so scans on their own grids would differ by it.
std::vector<ScanResult> on_one_grid(std::vector<ScanSpec> specs, const phantoms::Phantom& phantom) {
  std::vector<ScanResult> out;
  std::vector<const seqsim::ScanPlan*> plans;
  out.reserve(specs.size());
  for (const ScanSpec& s : specs) out.push_back(run_tr_loop(s));
  for (const ScanResult& r : out) plans.push_back(&r.plan);
  const seqsim::CommonGrid g =
      seqsim::common_grid(plans, phantom, out.front().scanner, specs.front().engine);
  for (size_t i = 0; i < specs.size(); ++i) {
    specs[i].engine.accuracy.fine_grid = g.grid;
    specs[i].engine.accuracy.bake_static_pose = g.baked;
    run_physics(out[i], specs[i], phantom);
  }
  return out;
}

// Every effect on (coils, B0, B1⁺, slab, noise, T2*, spin history), all scans on one fine grid:
// judged against the 6-DOF truth-corrected scan, the optical 6-DOF scan is within 1/5 of the
// uncorrected one's distance, on the noiseless images (each scan's noise is its own draw; the
// noisy figures and the noise floor, two draws of one scan, are printed beside them, and the
// residual of truth correction itself against the stationary scan: the scanner-fixed fields the
// object moves through, which no tracker removes).
TEST(TrackerKinds, OpticalSixDofWithEveryEffectAgainstTruthSixDof) {
  const seqsim::Protocol p = fig9_timing_protocol();
  const auto motion = phantoms::make_scenario("fig9-moderate", p.scan_duration_s(), 1);
  const auto phantom = phantoms::make_phantom("pineapple");
  const char* fx = "all";
  ScanSpec truth6 = spec(p, motion, Correction::kTruth, fx, "t6");
  truth6.dof = 6;
  const auto r = on_one_grid(
      {spec(p, held_pose(motion, 0.0), Correction::kNone, fx, "s"), truth6,
       kind(spec(p, motion, Correction::kTracker, fx, "o6"), board::TrackerKind::kOptical, 6),
       spec(p, motion, Correction::kNone, fx, "n")},
      phantom);
  const ScanResult &still = r[0], &t6 = r[1], &o6 = r[2], &none = r[3];
  const double e_o6 = nrmse(o6.noiseless, t6.noiseless),
               e_none = nrmse(none.noiseless, t6.noiseless);
  std::printf(
      "fig9-moderate, all effects, one grid, NRMSE vs truth-6: optical-6 %.4f, none %.4f (ratio "
      "%.1f); noisy: %.4f, %.4f, noise floor %.4f; truth-6 vs stationary %.4f (noiseless)\n",
      e_o6, e_none, e_none / e_o6, nrmse(o6.image, t6.image), nrmse(none.image, t6.image),
      nrmse(t6.noise_repeats.at(0), t6.image), nrmse(t6.noiseless, still.noiseless));
  EXPECT_LE(e_o6, e_none / 5);
}

// Latency prediction on the images: fig9-moderate, the VectOrient device, every effect, one fine
// grid. Against the truth-corrected scan (3 DOF, as the device; the scanner-fixed physics is then
// the same on both sides), constant-rate prediction lowers the noiseless NRMSE; the change is
// printed beside the noise floor (two noise draws of one scan), which it is to be read against.
TEST(TrackerKinds, PredictionOnFig9ModerateAgainstTheNoiseFloor) {
  const seqsim::Protocol p = fig9_timing_protocol();
  const auto motion = phantoms::make_scenario("fig9-moderate", p.scan_duration_s(), 1);
  const auto phantom = phantoms::make_phantom("pineapple");
  const char* fx = "all";
  ScanSpec predicted = spec(p, motion, Correction::kTracker, fx, "cr");
  predicted.tracker.predict = loop::Prediction::kConstantRate;
  const auto r = on_one_grid({spec(p, motion, Correction::kTruth, fx, "t"),
                              spec(p, motion, Correction::kTracker, fx, "v"), predicted},
                             phantom);
  const ScanResult &truth = r[0], &plain = r[1], &cr = r[2];
  const double q_plain = nrmse(plain.noiseless, truth.noiseless),
               q_cr = nrmse(cr.noiseless, truth.noiseless),
               n_plain = nrmse(plain.image, truth.image), n_cr = nrmse(cr.image, truth.image),
               floor = nrmse(truth.noise_repeats.at(0), truth.image);
  std::printf(
      "fig9-moderate, VectOrient, all effects, one grid, NRMSE vs truth: none %.4f → constant-rate "
      "%.4f noiseless (change %.4f); noisy %.4f → %.4f; noise floor %.4f; delay_fit %.2f → %.2f "
      "ms\n",
      q_plain, q_cr, q_plain - q_cr, n_plain, n_cr, floor, plain.summary.delay_fit_ms,
      cr.summary.delay_fit_ms);
  EXPECT_LT(q_cr, q_plain);
  EXPECT_LE(std::abs(cr.summary.delay_fit_ms), 2.0);
}

}  // namespace
}  // namespace pmc::experiments
