// The first pose's frame (EngineAccuracy::first_pose_frame, docs/engine.md): a scan corrected with
// the true pose from a rotated first pose, G = A(t)·A(t₀)ᵀ, samples k_O = A(t₀)ᵀ·k_L — a rotated
// box in the object frame, but the logical grid with the phantom rotated about the centre by A(t₀).
// The engine simulates it so, on the separable path. The physics must not change: against direct
// summation of the same problem, and against the object frame's 3D path up to the raster's grid
// dependence; scans that gain nothing stay in the object frame.
#include <gtest/gtest.h>

#include <cstdio>

#include "direct_util.hpp"

using namespace pmc;
using namespace pmc::seqsim;
using seqsim_test::Err;
using seqsim_test::rel_error;
using seqsim_test::tiny;

namespace {

const Eigen::Vector3d kAxis = Eigen::Vector3d(0.3, -0.5, 0.8).normalized();
const Eigen::Vector3d kCentre(3, -4, 2);

Eigen::Quaterniond about(const Eigen::Vector3d& axis, double deg) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(deg * M_PI / 180, axis));
}

// tiny() from `start_deg` about kAxis, then swept a further 6° about another axis with a drift, a
// new pose every line. corrected: G = A(t)·A(t₀)ᵀ (pmcsim's truth correction), else G = I.
ScanPlan sweep_from(double start_deg, bool corrected) {
  ScanPlan plan = plan_fixed(tiny(), {}, Eigen::Matrix3d::Identity(), kCentre);
  const Eigen::Quaterniond q0 = about(kAxis, start_deg);
  const Eigen::Vector3d turn = Eigen::Vector3d(2, 1, -3).normalized();
  const double n = double(plan.lines.size());
  for (auto& l : plan.lines) {
    const double f = l.tr / n;
    l.pose.q_scanner_from_object = about(turn, 6 * f) * q0;
    l.pose.d_mm = Eigen::Vector3d(0.8, -0.5, 1.2) * f;
  }
  const Eigen::Matrix3d A0 = plan.lines.front().pose.q_scanner_from_object.toRotationMatrix();
  if (corrected)
    for (auto& l : plan.lines)
      l.G = l.pose.q_scanner_from_object.toRotationMatrix() * A0.transpose();
  return plan;
}

// The problem the frame stands for, written out from its definition: the phantom rotated about the
// centre by R0 = A(t₀), every line's rotation A·R0ᵀ, its translation and G unchanged.
struct Rotated {
  ScanPlan plan;
  phantoms::Phantom phantom;
};
Rotated rotated(const ScanPlan& plan, const phantoms::Phantom& ph) {
  const Eigen::Quaterniond r0 = plan.lines.front().pose.q_scanner_from_object.normalized();
  const Eigen::Matrix3d R0 = r0.toRotationMatrix();
  Rotated r{plan, phantoms::transformed(ph, R0, plan.centre_mm - R0 * plan.centre_mm)};
  for (auto& l : r.plan.lines)
    l.pose.q_scanner_from_object = l.pose.q_scanner_from_object.normalized() * r0.conjugate();
  return r;
}

EngineOptions options(const char* effects) {
  EngineOptions o = seqsim_test::small_case(effects, 2);
  o.accuracy.supersample = 4;
  return o;
}

EngineOptions object_frame(EngineOptions o) {
  o.accuracy.first_pose_frame = false;
  return o;
}

const phantoms::ScannerGeometry kScanner = phantoms::ScannerGeometry::defaults(8);

}  // namespace

// 20° oblique first pose, a 6° sweep after it, off-centre pivot, translations. Against direct
// summation (exact pose per line, exact time per sample, exact coil fields) of the same physics on
// the frame's own fine object: coils ≤ 1e-3 and all effects but noise ≤ 1e-2, the engine's limits
// (docs/engine.md, Accuracy). Against the object frame's 3D path without b0: the raster on two
// grids (≤ 1e-2, as baking, bake_test.cpp); with b0 the field model's grid dependence is larger
// and is not asserted here.
TEST(FirstPoseFrame, TruthCorrectedScanFromARotatedPoseMatchesDirectSummation) {
  const ScanPlan plan = sweep_from(20, true);
  const phantoms::Phantom ph = phantoms::make_phantom("pineapple");
  for (const char* effects : {"coils", "coils,b0,b1,slab,t2star"}) {
    const bool b0 = std::string(effects).find("b0") != std::string::npos;
    const EngineOptions o = options(effects);
    const EnginePlan e = make_engine_plan({&plan}, ph, kScanner, o);
    ASSERT_TRUE(e.first_pose_frame) << effects;
    ASSERT_TRUE(e.separable) << effects;
    const EnginePlan e_obj = make_engine_plan({&plan}, ph, kScanner, object_frame(o));
    ASSERT_FALSE(e_obj.first_pose_frame);
    ASSERT_FALSE(e_obj.separable);
    EngineStats st, st_obj;
    const KSpace k = simulate(plan, ph, kScanner, o, &st);
    ASSERT_TRUE(st.first_pose_frame);
    ASSERT_GT(st.n_nodes, 1);
    const Rotated r = rotated(plan, ph);
    const Err vs_direct =
        rel_error(k.data, seqsim_test::direct_in_object_frame(r.plan, r.phantom, o).data);
    const Err vs_object =
        rel_error(k.data, simulate(plan, ph, kScanner, object_frame(o), &st_obj).data);
    std::printf(
        "first pose's frame, %s: %d nodes, %dx%dx%d (object frame %dx%dx%d); vs direct summation "
        "%.2e (max %.2e); vs the object frame's 3D path %.2e (max %.2e)\n",
        effects, st.n_nodes, st.fine_n[0], st.fine_n[1], st.fine_n[2], st_obj.fine_n[0],
        st_obj.fine_n[1], st_obj.fine_n[2], vs_direct.norm, vs_direct.max, vs_object.norm,
        vs_object.max);
    EXPECT_EQ(st.n_nodes, st_obj.n_nodes) << effects;
    EXPECT_LE(vs_direct.norm, b0 ? 1e-2 : 1e-3) << effects;
    if (!b0) {
      EXPECT_LE(vs_object.norm, 1e-2);
    }
  }
}

// The frame is the written-out problem, bit for bit: the same k-space as the rotated phantom with
// the rotated line poses simulated in its own object frame.
TEST(FirstPoseFrame, IsTheRotatedProblemBitForBit) {
  const ScanPlan plan = sweep_from(20, true);
  const phantoms::Phantom ph = phantoms::make_phantom("pineapple");
  const EngineOptions o = options("coils,b0,b1,slab,t2star");
  const Rotated r = rotated(plan, ph);
  EngineStats st;
  const KSpace explicit_run = simulate(r.plan, r.phantom, kScanner, object_frame(o), &st);
  ASSERT_TRUE(st.separable);
  EXPECT_TRUE(simulate(plan, ph, kScanner, o).data == explicit_run.data);
}

// Which scans take the frame: every scan that starts at one rotated pose — truth-corrected (along
// x: separable), uncorrected (not along x in either frame: the 3D path), both shared — and none
// that starts at the identity; a scan given a fine grid (common grids are in the object frame) and
// a scan whose readouts are along x only in the object frame (G = A) stay there.
TEST(FirstPoseFrame, EveryScanFromOneRotatedFirstPoseAndNoOtherTakesIt) {
  const phantoms::Phantom ph = phantoms::make_phantom("pineapple");
  const EngineOptions o = options("coils,b1");
  const ScanPlan from_identity = sweep_from(0, true), uncorrected = sweep_from(20, false),
                 corrected = sweep_from(20, true);
  const EnginePlan a = make_engine_plan({&from_identity}, ph, kScanner, o);
  EXPECT_FALSE(a.first_pose_frame);
  EXPECT_TRUE(a.separable);
  const EnginePlan b = make_engine_plan({&uncorrected}, ph, kScanner, o);
  EXPECT_TRUE(b.first_pose_frame);
  EXPECT_FALSE(b.separable);
  const EnginePlan shared = make_engine_plan({&corrected, &uncorrected}, ph, kScanner, o);
  EXPECT_TRUE(shared.first_pose_frame);
  EXPECT_FALSE(shared.separable);
  // A given fine grid is in the object frame: the common grid of scans compared with each other
  // is, and a scan given it stays there.
  EngineOptions on_grid = o;
  on_grid.accuracy.fine_grid = common_grid({&corrected, &from_identity}, ph, kScanner, o).grid;
  EXPECT_FALSE(make_engine_plan({&corrected}, ph, kScanner, on_grid).first_pose_frame);
  EXPECT_EQ(common_grid({&corrected}, ph, kScanner, o).grid.n,
            make_engine_plan({&corrected}, ph, kScanner, object_frame(o)).grid.n);
  EXPECT_FALSE(make_engine_plan({&corrected}, ph, kScanner, object_frame(o)).first_pose_frame);
  // Held at the rotated pose under G = A: k_O = k_L in the object frame already, R0·k_L in the
  // first pose's.
  const phantoms::Pose at{about(kAxis, 20), Eigen::Vector3d::Zero()};
  const ScanPlan absolute =
      plan_fixed(tiny(), at, at.q_scanner_from_object.toRotationMatrix(), kCentre);
  const EnginePlan g_a = make_engine_plan({&absolute}, ph, kScanner, o);
  EXPECT_FALSE(g_a.first_pose_frame);
  EXPECT_TRUE(g_a.separable);
}
