// Static pose baked into the phantom (EngineAccuracy::bake_static_pose, docs/engine.md): a scan
// held at one rotated pose under G = I is simulated as the phantom moved into that pose at the
// identity pose, on the smaller grid that frame needs. It must match direct summation of that
// problem and the object-frame (unbaked) simulation of the original one; scans that gain nothing
// stay unbaked.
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

const Eigen::Vector3d kAxis = Eigen::Vector3d(0.3, -0.5, 0.8).normalized();
const Eigen::Vector3d kCentre(3, -4, 2);

phantoms::Pose oblique(double deg) {
  return {Eigen::Quaterniond(Eigen::AngleAxisd(deg * M_PI / 180, kAxis)),
          Eigen::Vector3d(1.5, -2.0, 0.7)};
}

// tiny() held at `pose` about kCentre; `corrected`: G = A.
ScanPlan held(const phantoms::Pose& pose, bool corrected = false) {
  const Eigen::Matrix3d G =
      corrected ? pose.q_scanner_from_object.toRotationMatrix() : Eigen::Matrix3d::Identity();
  return plan_fixed(tiny(), pose, G, kCentre);
}

// So that k, not the spacing cap, sets the fine spacing (≈ 2.3 / 2.8 / 6 mm on tiny()'s k in the
// scanner frame), with the tests' finer raster.
EngineOptions options(const char* effects) {
  EngineOptions o = seqsim_test::small_case(effects, 2);
  o.accuracy.grid_factor = 7;
  o.accuracy.max_spacing_mm = 8;
  o.accuracy.supersample = 4;
  o.accuracy.bake_static_pose = true;  // off by default (engine.hpp)
  return o;
}

// The object frame (neither baked nor the first pose's frame, which a held rotated pose would
// otherwise take).
EngineOptions unbaked(EngineOptions o) {
  o.accuracy.bake_static_pose = false;
  o.accuracy.first_pose_frame = false;
  return o;
}

// The baked problem written out: the phantom moved into the plan's pose, every line at the
// identity.
ScanPlan at_identity(ScanPlan plan) {
  for (auto& l : plan.lines) l.pose = {};
  return plan;
}
phantoms::Phantom moved(const phantoms::Phantom& ph, const ScanPlan& plan) {
  const phantoms::Pose& p = plan.lines.front().pose;
  const Eigen::Matrix3d A = p.q_scanner_from_object.normalized().toRotationMatrix();
  return phantoms::transformed(ph, A, plan.centre_mm - A * plan.centre_mm + p.d_mm);
}

KSpace direct(const ScanPlan& plan, const phantoms::Phantom& ph,
              const phantoms::ScannerGeometry& scanner, const EngineOptions& o) {
  FineObject obj = build_fine_object(plan, ph, o, choose_fine_grid(plan, ph, o));
  VoxelPhysics exact(obj, ph, scanner, plan.protocol, o.physics.effects,
                     o.physics.effects.coils ? o.physics.n_coils : 1, plan.centre_mm, 0.0, 2);
  obj.df_ref_hz = mean_object_field_hz(obj, exact.frame(plan.lines.front().pose).b_object,
                                       scanner.larmor_hz_per_ppm());
  return simulate_direct(plan, exact, 2);
}

struct Case {
  Err baked_vs_direct, baked_vs_unbaked;
  EngineStats baked, plain;
  bool same_as_explicit =
      false;  // baked run == the moved phantom at identity poses, unbaked, bit for bit
};

// The held plan baked against direct summation of the baked problem, against the engine's explicit
// run of that problem, and against the object-frame (unbaked) run.
Case compare(const ScanPlan& plan, const phantoms::Phantom& ph,
             const phantoms::ScannerGeometry& scanner, const EngineOptions& o) {
  Case c;
  const KSpace baked = simulate(plan, ph, scanner, o, &c.baked);
  const KSpace plain = simulate(plan, ph, scanner, unbaked(o), &c.plain);
  const ScanPlan identity = at_identity(plan);
  const phantoms::Phantom there = moved(ph, plan);
  c.baked_vs_direct = rel_error(baked.data, direct(identity, there, scanner, o).data);
  c.baked_vs_unbaked = rel_error(baked.data, plain.data);
  c.same_as_explicit = simulate(identity, there, scanner, unbaked(o)).data == baked.data;
  return c;
}

std::string size_text(const EngineStats& s) {
  return std::to_string(s.fine_n[0]) + "x" + std::to_string(s.fine_n[1]) + "x" +
         std::to_string(s.fine_n[2]);
}

void report(const char* what, const Case& c) {
  std::printf("%s: baked %s vs direct %.2e (max %.2e); vs unbaked %s %.2e (max %.2e)\n", what,
              size_text(c.baked).c_str(), c.baked_vs_direct.norm, c.baked_vs_direct.max,
              size_text(c.plain).c_str(), c.baked_vs_unbaked.norm, c.baked_vs_unbaked.max);
}

}  // namespace

// (a), (b): 25° oblique, off-centre, translated, G = I, coils + B1 + slab + B0 + T2*. The limit for
// all effects but noise against direct summation is the effect tests' 1e-2 (nodes_test,
// effects_test). Baked and unbaked differ by their fine grids (2.3 / 2.9 / 6.1 mm against 1.8 / 2.0
// / 3.5 mm here): with b0 by the field model's dependence on grid and padded domain (1.4e-1
// here, 5.5e-2 with a 40 mm margin; exact where the grids map onto each other, below), without it
// by the raster's (4.6e-3).
TEST(BakeStaticPose, HeldObliqueScanMatchesDirectSummation) {
  const ScanPlan plan = held(oblique(25));
  const phantoms::Phantom ph = phantoms::make_phantom("pineapple");
  const auto scanner = phantoms::ScannerGeometry::defaults(8);
  const EngineOptions o = options("coils,b1,slab,b0,t2star");
  ASSERT_TRUE(common_grid({&plan}, ph, scanner, o).baked);
  const Case all = compare(plan, ph, scanner, o);
  report("held 25 deg, coils+b1+slab+b0+t2star", all);
  EXPECT_TRUE(all.baked.pose_baked);
  EXPECT_FALSE(all.plain.pose_baked);
  EXPECT_TRUE(all.same_as_explicit);
  EXPECT_LE(all.baked_vs_direct.norm, 1e-2);
  const Err plain = rel_error(simulate(plan, ph, scanner, unbaked(o)).data,
                              seqsim_test::direct_reference(plan, ph, o).data);
  std::printf("  unbaked vs its own direct sum: %.2e (max %.2e)\n", plain.norm, plain.max);
  EXPECT_LE(plain.norm, 1e-2);
  // (b) the baked grid is smaller, and it is the one common_grid reports.
  const phantoms::Grid3 g = common_grid({&plan}, ph, scanner, o).grid,
                        g0 = common_grid({&plan}, ph, scanner, unbaked(o)).grid;
  EXPECT_EQ(all.baked.fine_n, g.n);
  EXPECT_EQ(all.plain.fine_n, g0.n);
  EXPECT_LT(g.size(), g0.size());

  const Case no_b0 = compare(plan, ph, scanner, options("coils,b1,slab,t2star"));
  report("held 25 deg, coils+b1+slab+t2star", no_b0);
  EXPECT_TRUE(no_b0.same_as_explicit);
  EXPECT_LE(no_b0.baked_vs_direct.norm, 1e-2);
  EXPECT_LE(no_b0.baked_vs_unbaked.norm, 1e-2);
}

// Against the exact answer of the original problem (additive phantom, effects off: the analytic
// transform at the rotated pose): the baked run is within the raster's error of its coarser grid.
TEST(BakeStaticPose, HeldObliqueScanMatchesTheAnalyticTransform) {
  const ScanPlan plan = held(oblique(25));
  const phantoms::Phantom ph = phantoms::make_phantom("ellipsoids");
  const auto scanner = phantoms::ScannerGeometry::defaults(8);
  EngineOptions o = options("none");
  o.accuracy.grid_factor = 14;  // 1.1 / 1.4 / 3.0 mm baked
  EngineStats st, st0;
  const KSpace baked = simulate(plan, ph, scanner, o, &st),
               plain = simulate(plan, ph, scanner, unbaked(o), &st0);
  const KSpace exact = simulate_analytic(plan, ph);
  const Err eb = rel_error(baked.data, exact.data), eu = rel_error(plain.data, exact.data),
            e = rel_error(baked.data, plain.data);
  std::printf(
      "ellipsoids held 25 deg vs analytic: baked %s %.2e (max %.2e), unbaked %s %.2e (max %.2e); "
      "baked vs "
      "unbaked %.2e\n",
      size_text(st).c_str(), eb.norm, eb.max, size_text(st0).c_str(), eu.norm, eu.max, e.norm);
  EXPECT_TRUE(st.pose_baked);
  EXPECT_LE(eb.norm, 2e-3);
  EXPECT_LE(eu.norm, 2e-3);
  EXPECT_LE(e.norm, 2e-3);
}

// Where the two frames' grids map onto each other voxel for voxel (90° about z: a permutation), the
// moved phantom at the identity pose is the object-frame scan — B0 included (b = Aᵀb̂0 against the
// moved phantom's dipole maps, the reference frequency) — to rounding. The rule does not bake this
// pose (the same number of voxels either way), so it is written out; the test above shows the
// engine's baked run is that same explicit problem bit for bit.
TEST(BakeStaticPose, TheMovedPhantomIsTheSamePhysicsWhereTheGridsCoincide) {
  const phantoms::Phantom ph = phantoms::make_phantom("pineapple");
  const auto scanner = phantoms::ScannerGeometry::defaults(8);
  const phantoms::Pose pose{
      Eigen::Quaterniond(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ())),
      Eigen::Vector3d::Zero()};
  const ScanPlan plan =
      plan_fixed(tiny(), pose, Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero());
  EngineOptions o = options("b0,t2star");
  o.accuracy.max_spacing_mm = 4;
  EXPECT_FALSE(common_grid({&plan}, ph, scanner, o).baked);
  const Err e = rel_error(simulate(at_identity(plan), moved(ph, plan), scanner, o).data,
                          simulate(plan, ph, scanner, o).data);
  std::printf("b0+t2star, 90 deg about z, moved phantom vs object frame: %.2e (max %.2e)\n", e.norm,
              e.max);
  EXPECT_LE(e.norm, 1e-5);
}

// (c) Baking gains nothing for a corrected scan at the same pose (G = A: k_O is axis-aligned
// already) and is never tried for a moving plan, nor when one line's pose differs in its last bit.
TEST(BakeStaticPose, CorrectedAndMovingScansAreNotBaked) {
  const phantoms::Phantom ph = phantoms::make_phantom("pineapple");
  const auto scanner = phantoms::ScannerGeometry::defaults(8);
  const EngineOptions o = options("coils,b0");
  EngineOptions bake_off = o;  // the first pose's frame as in o: baking's own decision
  bake_off.accuracy.bake_static_pose = false;
  auto same_grid = [&](const ScanPlan& plan, const char* what) {
    EXPECT_FALSE(common_grid({&plan}, ph, scanner, o).baked) << what;
    const phantoms::Grid3 on = common_grid({&plan}, ph, scanner, o).grid,
                          off = common_grid({&plan}, ph, scanner, bake_off).grid;
    EXPECT_EQ(on.n, off.n) << what;
    EXPECT_EQ(on.spacing_mm, off.spacing_mm) << what;
    EXPECT_EQ(on.origin_mm, off.origin_mm) << what;
  };
  const ScanPlan corrected = held(oblique(25), true);
  same_grid(corrected, "G = A");
  EngineStats st;
  EXPECT_TRUE(simulate(corrected, ph, scanner, o, &st).data ==
              simulate(corrected, ph, scanner, unbaked(o)).data);
  EXPECT_FALSE(st.pose_baked);
  same_grid(seqsim_test::oblique_sweep(25, kAxis, Eigen::Vector3d(0.1, 0, 0), false), "sweep");
  ScanPlan nudged = held(oblique(25));
  ASSERT_TRUE(common_grid({&nudged}, ph, scanner, o).baked);
  auto& d = nudged.lines.back().pose.d_mm.x();
  d = std::nextafter(d, 10.0);
  same_grid(nudged, "last line 1 ulp off");
  // Two plans of one pose but different rotation centres are two placements of the object.
  const ScanPlan a = held(oblique(25));
  ScanPlan b = a;
  b.centre_mm.x() += 1;
  EXPECT_FALSE(common_grid({&a, &b}, ph, scanner, o).baked);
}

// (d) At the identity rotation (translated or not) baking gains nothing: bit-identical either way.
TEST(BakeStaticPose, IdentityRotationIsBitIdenticalWithTheFlagOnOrOff) {
  const phantoms::Phantom ph = phantoms::make_phantom("pineapple");
  const auto scanner = phantoms::ScannerGeometry::defaults(8);
  const EngineOptions o = options("coils,b1,slab,b0,t2star,noise");
  for (const phantoms::Pose& pose :
       {phantoms::Pose{}, phantoms::Pose{Eigen::Quaterniond::Identity(), {2, -1, 0.5}}}) {
    const ScanPlan plan = held(pose);
    EXPECT_FALSE(common_grid({&plan}, ph, scanner, o).baked);
    EngineStats st;
    EXPECT_TRUE(simulate(plan, ph, scanner, o, &st).data ==
                simulate(plan, ph, scanner, unbaked(o)).data);
    EXPECT_FALSE(st.pose_baked);
  }
}

// (e) A given fine_grid is read in the frame the rule picks: common_grid's grid passed back in
// changes nothing (bit-identical), and the object-frame grid of the same scan does not fit there.
TEST(BakeStaticPose, AGivenFineGridIsInTheBakedFrame) {
  const ScanPlan plan = held(oblique(25));
  const phantoms::Phantom ph = phantoms::make_phantom("pineapple");
  const auto scanner = phantoms::ScannerGeometry::defaults(8);
  EngineOptions o = options("coils,b0,t2star");
  const KSpace own = simulate(plan, ph, scanner, o);
  o.accuracy.fine_grid = common_grid({&plan}, ph, scanner, o).grid;
  EngineStats st;
  EXPECT_TRUE(simulate(plan, ph, scanner, o, &st).data == own.data);
  EXPECT_TRUE(st.pose_baked);
  EXPECT_EQ(st.fine_n, o.accuracy.fine_grid->n);
  o.accuracy.fine_grid.reset();
  o.accuracy.fine_grid = common_grid({&plan}, ph, scanner, unbaked(o)).grid;
  EXPECT_THROW(simulate(plan, ph, scanner, o), Error);
}

// (3) gradnl with a baked pose: the warp at the identity pose of the moved phantom is the same
// physics. Against direct summation with displaced encoding positions (5 mm at 100 mm, as
// test_gradnl.cpp) and the object-frame run; without gradnl the same scan is far off.
TEST(BakeStaticPose, GradientNonlinearityWithABakedPose) {
  const ScanPlan plan = held(oblique(25));
  const phantoms::Phantom ph = phantoms::make_phantom("pineapple");
  auto scanner = phantoms::ScannerGeometry::defaults(8);
  scanner.gradnl_strength = 5.0;
  const EngineOptions o = options("coils,b1,slab,t2star,gradnl");
  ASSERT_TRUE(common_grid({&plan}, ph, scanner, o).baked);
  const Case c = compare(plan, ph, scanner, o);
  report("held 25 deg, coils+b1+slab+t2star+gradnl (5 mm at 100 mm)", c);
  EngineOptions off = o;
  off.physics.effects.gradnl = false;
  const Err without =
      rel_error(simulate(plan, ph, scanner, off).data, simulate(plan, ph, scanner, o).data);
  std::printf("  gradnl off vs on (baked): %.2e\n", without.norm);
  EXPECT_TRUE(c.baked.pose_baked);
  EXPECT_LE(c.baked_vs_direct.norm, 1e-2);
  EXPECT_LE(c.baked_vs_unbaked.norm, 1e-2);
  EXPECT_GE(without.norm, 5 * c.baked_vs_unbaked.norm);
}
