// The separable path (seqsim/src/separable.hpp): scans whose every readout runs along the object's
// x axis — corrected with the true pose, or still at the identity without correction — are
// transformed axis by axis with each axis's kernel taps right after its FFT. It is the same NUFFT
// as the general 3D path, so the two must agree to float rounding; its coil groups must not change
// a bit; scans with a line off the object's x axis must not take it.
#include <gtest/gtest.h>

#include <cstdio>

#include "direct_util.hpp"

using namespace pmc;
using namespace pmc::seqsim;

namespace {

ScanPlan corrected_sweep() {
  return seqsim_test::oblique_sweep(6.0, Eigen::Vector3d(2, 1, -3).normalized(),
                                    Eigen::Vector3d(0.2, -0.1, 0.3), true);
}

KSpace run(const ScanPlan& plan, const EngineOptions& o, EngineStats* st,
           const char* phantom = "pineapple") {
  return simulate(plan, phantoms::make_phantom(phantom), phantoms::ScannerGeometry::defaults(8), o,
                  st);
}

}  // namespace

// The corrected sweep with these effects on both paths: both must place the same nodes (several)
// and agree to float rounding.
static void corrected_sweep_on_both_paths(const char* effects, int coils, const char* what) {
  const ScanPlan plan = corrected_sweep();
  EngineOptions o = seqsim_test::small_case(effects, coils);
  EngineStats sep_st, gen_st;
  const KSpace sep = run(plan, o, &sep_st);
  o.accuracy.separable_lines = false;
  const KSpace gen = run(plan, o, &gen_st);
  ASSERT_TRUE(sep_st.separable);
  ASSERT_FALSE(gen_st.separable);
  ASSERT_GT(sep_st.n_nodes, 2);
  EXPECT_EQ(sep_st.n_nodes, gen_st.n_nodes);
  ASSERT_EQ(sep.n_lines_complete, sep.n_lines);
  const seqsim_test::Err e = seqsim_test::rel_error(sep.data, gen.data);
  std::printf(
      "separable vs general path, corrected 0-6 deg sweep, %d nodes, %s: normwise %.2e, max %.2e\n",
      sep_st.n_nodes, what, e.norm, e.max);
  EXPECT_LE(e.norm, 1e-5);
  EXPECT_LE(e.max, 1e-5);
}

TEST(Separable, CorrectedMotionEqualsTheGeneralPath) {
  corrected_sweep_on_both_paths("coils,b0,b1,slab,t2star", 3, "all effects but noise");
}

TEST(Separable, CorrectedMotionUnderGradientNonlinearityEqualsTheGeneralPath) {
  // gradnl rebuilds the apparent object per node: its own active voxels and weights.
  corrected_sweep_on_both_paths("coils,b1,slab,t2star,gradnl", 2, "gradnl");
}

TEST(Separable, StillScanUnderNoCorrectionEqualsTheGeneralPathAndTheDirectSum) {
  const ScanPlan plan = plan_fixed(seqsim_test::tiny(), {}, Eigen::Matrix3d::Identity());
  EngineOptions o = seqsim_test::small_case("coils,b0", 4);
  EngineStats sep_st, gen_st;
  const KSpace sep = run(plan, o, &sep_st, "ellipsoids");
  o.accuracy.separable_lines = false;
  const KSpace gen = run(plan, o, &gen_st, "ellipsoids");
  ASSERT_TRUE(sep_st.separable);
  const seqsim_test::Err e = seqsim_test::rel_error(sep.data, gen.data);
  const KSpace ref = seqsim_test::direct_reference(plan, phantoms::make_phantom("ellipsoids"), o);
  const seqsim_test::Err es = seqsim_test::rel_error(sep.data, ref.data),
                         eg = seqsim_test::rel_error(gen.data, ref.data);
  std::printf(
      "still scan: separable vs general %.2e (max %.2e); vs direct sum: separable %.2e, general "
      "%.2e\n",
      e.norm, e.max, es.norm, eg.norm);
  EXPECT_LE(e.norm, 1e-5);
  EXPECT_LE(e.max, 1e-5);
  EXPECT_LE(
      es.norm,
      eg.norm + 1e-5);  // as close to the direct sum as the general path (B0's segments set both)
}

TEST(Separable, CoilGroupsGiveBitIdenticalKSpace) {
  const ScanPlan plan = corrected_sweep();
  const EngineOptions whole = seqsim_test::small_case("coils,b0,t2star", 3);
  EngineStats st;
  const KSpace ref = run(plan, whole, &st);
  ASSERT_TRUE(st.separable);
  EngineOptions part = whole;
  part.resources.grid_memory_gib = 1e-6;  // less than one coil's passes: one coil a group
  const KSpace ks = run(plan, part, nullptr);
  EXPECT_TRUE(ks.data == ref.data) << "normwise " << seqsim_test::rel_error(ks.data, ref.data).norm;
}

TEST(Separable, SharedPlansEqualTheirOwnScans) {
  const ScanPlan a = corrected_sweep();
  const ScanPlan b = a;  // the same plan twice: one node's passes serve both
  const phantoms::Phantom ph = phantoms::make_phantom("ellipsoids");
  const auto scanner = phantoms::ScannerGeometry::defaults(8);
  const EngineOptions o = seqsim_test::small_case("coils,b0", 2);
  EngineStats st;
  const std::vector<KSpace> both = simulate_shared({&a, &b}, ph, scanner, o, &st);
  ASSERT_TRUE(st.separable);
  const KSpace own = simulate(a, ph, scanner, o);
  ASSERT_EQ(both.size(), 2u);
  EXPECT_TRUE(both[0].data == own.data);
  EXPECT_TRUE(both[1].data == own.data);
}

TEST(Separable, OnlyWhenEveryLineRunsAlongTheObjectsX) {
  EngineOptions o = seqsim_test::small_case("coils", 2);
  EngineStats st;
  // Uncorrected motion: k_O turns with the object.
  run(seqsim_test::oblique_sweep(3.0, Eigen::Vector3d(0, 0, 1), Eigen::Vector3d::Zero(), false), o,
      &st, "sphere");
  EXPECT_FALSE(st.separable);
  // A still scan at a rotated pose without correction: in the object frame its k_O is rotated; in
  // the first pose's frame (the default) it is the logical grid.
  phantoms::Pose tilted;
  tilted.q_scanner_from_object =
      Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 1, 0).normalized()));
  const ScanPlan still = plan_fixed(seqsim_test::tiny(), tilted, Eigen::Matrix3d::Identity());
  run(still, o, &st, "sphere");
  EXPECT_TRUE(st.separable);
  EXPECT_TRUE(st.first_pose_frame);
  EngineOptions object_frame = o;
  object_frame.accuracy.first_pose_frame = false;
  run(still, object_frame, &st, "sphere");
  EXPECT_FALSE(st.separable);
  // The same pose under G = A: k_O = Aᵀ·A·k_L = k_L.
  run(plan_fixed(seqsim_test::tiny(), tilted, tilted.q_scanner_from_object.toRotationMatrix()), o,
      &st, "sphere");
  EXPECT_TRUE(st.separable);
}
