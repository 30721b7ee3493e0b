// FOV-shift correction (LinePlan::fov_shift_mm, docs/engine.md "FOV shift"): with G = A(t)·A(t₀)ᵀ
// the moving object is the reference object moved by Δ = (I − G)·c + d − G·d₀ in the scanner frame;
// a sequence that demodulates by e^{+i2π k_S·Δ} and excites its slab Δ·n̂ along the normal sees
// the reference object. Truth correction with all six degrees of freedom must then give the
// stationary scan's k-space, under the conditions that make it exact:
//   - no scanner-fixed field the object moves through: coils, b0 (shim and the dipole field's
//     orientation), b1 and gradnl off;
//   - the slab follows Δ (or covers object and motion) — here a slab thinner than the object, so
//     that its edges cut through it and only the shift keeps them in place;
//   - spin history at its steady state: every voxel's flip is the same every TR once the slab
//     follows, so the history stays there;
//   - receiver noise off, or the same noise seed in both scans (here: the same seed).
// Rotation-only correction of the same motion (dof 3) leaves (I − G)·c + d − G·d₀ uncorrected.
#include <gtest/gtest.h>

#include <cstdio>

#include "direct_util.hpp"
#include "pmc/core/error.hpp"

using namespace pmc;
using namespace pmc::seqsim;
using seqsim_test::Err;
using seqsim_test::rel_error;
using seqsim_test::tiny;

namespace {

const Eigen::Vector3d kPivot(6, -9, 5);  // off the isocentre
const phantoms::ScannerGeometry kScanner = phantoms::ScannerGeometry::defaults(8);

Eigen::Quaterniond about(const Eigen::Vector3d& axis, double deg) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(deg * M_PI / 180, axis.normalized()));
}

// tiny() with a slab of 70 mm (the pineapple is ~110 mm tall) and 8 mm edges.
Protocol thin_slab() {
  Protocol p = tiny();
  p.slab_mm = 70;
  p.slab_edge_mm = 8;
  p.validate("test");
  return p;
}

// A rigid motion about kPivot: from a first pose 4° about one axis, a further 5° about another
// and a displacement of (1.5, −2, 2.5) mm, smoothly over the scan, sampled every 2 ms.
phantoms::Trajectory wobble(double duration_s) {
  std::vector<phantoms::PoseSample> s;
  for (double t = 0; t <= duration_s + 0.01; t += 0.002) {
    const double f = 0.5 - 0.5 * std::cos(M_PI * std::min(1.0, t / duration_s));
    phantoms::PoseSample p;
    p.t_s = t;
    p.pose.q_scanner_from_object =
        about(Eigen::Vector3d(2, 1, -3), 5 * f) * about(Eigen::Vector3d(0.3, -0.5, 0.8), 4);
    p.pose.d_mm = Eigen::Vector3d(1.5, -2, 2.5) * f;
    s.push_back(p);
  }
  return phantoms::Trajectory(std::move(s), kPivot);
}

double duration_s(const Protocol& p) { return p.n_lines() * p.tr_ms * 1e-3; }

// The motion scanned with truth correction of `dof` degrees of freedom.
ScanPlan corrected(const Protocol& p, const phantoms::Trajectory& motion, int dof) {
  auto truth = make_truth_correction(motion, tr_timing(p, 0).t_echo_s);
  return plan_scan(p, motion, *truth, dof);
}

// Held at the motion's first pose, uncorrected: what the corrected scans should see.
ScanPlan stationary(const Protocol& p, const phantoms::Trajectory& motion) {
  return plan_fixed(p, motion.at(tr_timing(p, 0).t_echo_s), Eigen::Matrix3d::Identity(),
                    motion.centre_mm());
}

EngineOptions exact_case() {
  EngineOptions o = seqsim_test::small_case("slab,t2star,spinhistory,noise", 1);
  o.physics.seed = 7;  // the same noise draw in every scan
  return o;
}

}  // namespace

// Δ of the truth source is (I − G)·c + d − G·d₀ written out from the poses.
TEST(FovShift, TruthShiftIsTheReferenceObjectsDisplacement) {
  const Protocol p = thin_slab();
  const phantoms::Trajectory motion = wobble(duration_s(p));
  const ScanPlan plan = corrected(p, motion, 6);
  const phantoms::Pose p0 = motion.at(plan.lines.front().t_echo_s);
  for (const LinePlan& l : plan.lines) {
    const Eigen::Matrix3d& G = l.G;
    const Eigen::Vector3d expected =
        (Eigen::Matrix3d::Identity() - G) * kPivot + l.pose.d_mm - G * p0.d_mm;
    ASSERT_LE((l.fov_shift_mm - expected).norm(), 1e-12) << "line " << l.tr;
  }
  EXPECT_GT(plan.lines.back().fov_shift_mm.norm(), 2.0);
  EXPECT_EQ(plan.lines.front().fov_shift_mm.norm(), 0.0);
  // dof 3 records no shift.
  for (const LinePlan& l : corrected(p, motion, 3).lines) ASSERT_EQ(l.fov_shift_mm.norm(), 0.0);
}

TEST(FovShift, SixDofTruthCorrectionEqualsTheStationaryScan) {
  const Protocol p = thin_slab();
  const phantoms::Trajectory motion = wobble(duration_s(p));
  const phantoms::Phantom ph = phantoms::make_phantom("pineapple");
  const EngineOptions o = exact_case();
  const ScanPlan still = stationary(p, motion), six = corrected(p, motion, 6),
                 three = corrected(p, motion, 3);
  // The slab cuts the object: without the shift's slab the k-space would differ.
  ASSERT_TRUE(make_engine_plan({&still}, ph, kScanner, o).slab_frame);
  EngineStats st;
  const KSpace k_still = simulate(still, ph, kScanner, o);
  const KSpace k_six = simulate(six, ph, kScanner, o, &st);
  const KSpace k_three = simulate(three, ph, kScanner, o);
  const Err e6 = rel_error(k_six.data, k_still.data), e3 = rel_error(k_three.data, k_still.data);
  std::printf("6-DOF truth vs stationary: %.2e (max %.2e), %d nodes; 3-DOF: %.2e\n", e6.norm,
              e6.max, st.n_nodes, e3.norm);
  EXPECT_GT(st.n_nodes, 1);  // the weights were computed at moving poses
  EXPECT_LE(e6.norm, 1e-5);
  EXPECT_GE(e3.norm, 0.05);
}

// The same with the analytic path (no grid: the shift's phase alone).
TEST(FovShift, SixDofTruthCorrectionIsExactOnTheAnalyticPath) {
  const Protocol p = tiny();
  const phantoms::Trajectory motion = wobble(duration_s(p));
  const phantoms::Phantom ph = phantoms::make_phantom("shepp-logan");
  ASSERT_TRUE(ph.additive);
  const Err e6 = rel_error(simulate_analytic(corrected(p, motion, 6), ph, 2).data,
                           simulate_analytic(stationary(p, motion), ph, 2).data);
  const Err e3 = rel_error(simulate_analytic(corrected(p, motion, 3), ph, 2).data,
                           simulate_analytic(stationary(p, motion), ph, 2).data);
  EXPECT_LE(e6.norm, 1e-6);
  EXPECT_GE(e3.norm, 0.05);
}

// With every effect the object moves through (coils, B0, B1⁺, the slab), a 6-DOF scan against
// direct summation of the same plan (exact pose per line, exact time per sample, the shift's phase
// and slab per voxel): the engine's limits (docs/engine.md, Accuracy).
TEST(FovShift, SixDofScanMatchesDirectSummation) {
  const Protocol p = thin_slab();
  const phantoms::Trajectory motion = wobble(duration_s(p));
  const phantoms::Phantom ph = phantoms::make_phantom("pineapple");
  const ScanPlan six = corrected(p, motion, 6);
  EngineOptions o = seqsim_test::small_case("coils,b0,b1,slab,t2star", 2);
  o.accuracy.supersample = 4;
  const Err e = seqsim_test::versus(seqsim_test::direct_reference(six, ph, o), six, ph, o);
  std::printf("6-DOF scan vs direct summation: %.2e (max %.2e)\n", e.norm, e.max);
  EXPECT_LE(e.norm, 1e-2);
}

TEST(FovShift, SixDofNeedsASixDofSource) {
  const Protocol p = tiny();
  const phantoms::Trajectory motion = wobble(duration_s(p));
  auto none = make_no_correction();
  EXPECT_FALSE(none->six_dof());
  EXPECT_THROW(plan_scan(p, motion, *none, 6), pmc::Error);
  EXPECT_EQ(parse_dof("3"), 3);
  EXPECT_EQ(parse_dof("6"), 6);
  for (const char* bad : {"", "4", "6dof", " 6"}) EXPECT_THROW(parse_dof(bad), pmc::Error) << bad;
}
