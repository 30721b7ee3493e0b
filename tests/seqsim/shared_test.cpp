// simulate_shared: plans of the same motion that differ only in their gradient rotations (a
// corrected and an uncorrected scan) share every time node's fill and FFT. Each result must be what
// simulate() or direct summation gives for that plan alone.
#include <gtest/gtest.h>

#include "sim_frame.hpp"  // detail::lines_of_all

#include "direct_util.hpp"
#include "pmc/core/error.hpp"

using namespace pmc;
using namespace pmc::seqsim;
using seqsim_test::rel_error;
using seqsim_test::tiny;

namespace {

const Eigen::Vector3d kAxis = Eigen::Vector3d(1, -2, 3).normalized();

// A 0→5° sweep about an oblique axis, a new pose every line; `corrected`: G = A (A(t0) = I).
ScanPlan sweep(bool corrected) {
  return seqsim_test::oblique_sweep(5.0, kAxis, Eigen::Vector3d(0.3, 0, -0.2), corrected);
}

EngineOptions options(const char* effects, int coils) {
  return seqsim_test::small_case(effects, coils);
}

// Direct summation for `plan` on the fine object of `grid_plan` (the grid the shared run uses).
KSpace direct_on(const ScanPlan& plan, const ScanPlan& grid_plan, const phantoms::Phantom& ph,
                 const EngineOptions& o) {
  const auto scanner = phantoms::ScannerGeometry::defaults(8);
  FineObject obj = build_fine_object(plan, ph, o, choose_fine_grid(grid_plan, ph, o));
  VoxelPhysics exact(obj, ph, scanner, plan.protocol, o.physics.effects, o.physics.n_coils,
                     plan.centre_mm, 0.0, 2);
  obj.df_ref_hz = mean_object_field_hz(obj, exact.frame(plan.lines.front().pose).b_object,
                                       scanner.larmor_hz_per_ppm());
  return simulate_direct(plan, exact, 2);
}

}  // namespace

TEST(SharedNodes, TheSamePlanTwiceIsBitIdenticalToSimulate) {
  const ScanPlan plan = sweep(true);
  const phantoms::Phantom ph = phantoms::make_phantom("ellipsoids");
  const auto scanner = phantoms::ScannerGeometry::defaults(8);
  const EngineOptions o = options("coils,b0,b1,slab,t2star,noise", 2);
  EngineStats alone_stats, shared_stats;
  const KSpace alone = simulate(plan, ph, scanner, o, &alone_stats);
  const std::vector<KSpace> shared = simulate_shared({&plan, &plan}, ph, scanner, o, &shared_stats);
  ASSERT_EQ(shared.size(), 2u);
  ASSERT_GT(alone_stats.n_nodes, 1);
  EXPECT_EQ(shared_stats.n_nodes, alone_stats.n_nodes);
  for (const KSpace& ks : shared) {
    EXPECT_EQ(ks.n_lines_complete, alone.n_lines_complete);
    EXPECT_EQ(ks.noise_sd, alone.noise_sd);
    EXPECT_TRUE(ks.data == alone.data);
  }
}

TEST(SharedNodes, CorrectedAndUncorrectedEachMatchDirectSummation) {
  const ScanPlan corrected = sweep(true), uncorrected = sweep(false);
  const phantoms::Phantom ph = phantoms::make_phantom("ellipsoids");
  const auto scanner = phantoms::ScannerGeometry::defaults(8);
  const EngineOptions o = options("coils", 4);
  EngineStats st;
  const std::vector<KSpace> shared =
      simulate_shared({&corrected, &uncorrected}, ph, scanner, o, &st);
  const ScanPlan grid_plan = detail::lines_of_all({&corrected, &uncorrected});
  const seqsim_test::Err ec =
      rel_error(shared[0].data, direct_on(corrected, grid_plan, ph, o).data);
  const seqsim_test::Err eu =
      rel_error(shared[1].data, direct_on(uncorrected, grid_plan, ph, o).data);
  std::printf(
      "shared nodes (%d), coils, 0-5 deg sweep: corrected normwise %.2e max %.2e; uncorrected "
      "%.2e, %.2e\n",
      st.n_nodes, ec.norm, ec.max, eu.norm, eu.max);
  EXPECT_GT(st.n_nodes, 1);
  EXPECT_LE(ec.norm, 1e-3);
  EXPECT_LE(eu.norm, 1e-3);
  // The two scans differ (G differs), so neither result is a copy of the other.
  EXPECT_GT(rel_error(shared[0].data, shared[1].data).norm, 0.05);
}

TEST(SharedNodes, PlansThatDifferInMoreThanTheirGradientsAreRejected) {
  const ScanPlan a = sweep(true);
  ScanPlan b = sweep(false);
  b.lines[7].pose.d_mm.x() += 0.5;
  const phantoms::Phantom ph = phantoms::make_phantom("sphere");
  EXPECT_THROW(
      simulate_shared({&a, &b}, ph, phantoms::ScannerGeometry::defaults(8), options("coils", 2)),
      pmc::Error);
  EXPECT_THROW(simulate_shared({}, ph, phantoms::ScannerGeometry::defaults(8), options("coils", 2)),
               pmc::Error);
}

// A common fine grid (EngineAccuracy::fine_grid): scans compared with each other are simulated on
// the grid all of them need. Giving a scan its own chosen grid changes nothing; a stationary scan
// on the common grid of itself and a rotated one runs on that grid and still matches direct
// summation there; a grid that is too coarse or too small is refused with one line.
TEST(FineGrid, TheChosenGridGivenExplicitlyIsBitIdentical) {
  const ScanPlan plan = sweep(true);
  const phantoms::Phantom ph = phantoms::make_phantom("ellipsoids");
  const auto scanner = phantoms::ScannerGeometry::defaults(8);
  EngineOptions o = options("coils,b0,t2star", 2);
  const KSpace own = simulate(plan, ph, scanner, o);
  o.accuracy.fine_grid = common_grid({&plan}, ph, scanner, o).grid;
  EXPECT_TRUE(simulate(plan, ph, scanner, o).data == own.data);
}

TEST(FineGrid, AStationaryScanRunsOnTheCommonGridAndMatchesDirectSummationThere) {
  const ScanPlan still =
      plan_fixed(tiny(), {}, Eigen::Matrix3d::Identity(), Eigen::Vector3d(3, -4, 2));
  ScanPlan moving =
      still;  // held 30° about the oblique axis, uncorrected: its object-frame k reach further
  for (auto& l : moving.lines)
    l.pose.q_scanner_from_object = Eigen::Quaterniond(Eigen::AngleAxisd(M_PI / 6, kAxis));
  const phantoms::Phantom ph = phantoms::make_phantom("ellipsoids");
  const auto scanner = phantoms::ScannerGeometry::defaults(8);
  EngineOptions o = options("coils", 2);
  o.accuracy.max_spacing_mm = 12;  // so that k, not the cap, sets the spacing
  const phantoms::Grid3 own = common_grid({&still}, ph, scanner, o).grid;
  const phantoms::Grid3 common = common_grid({&still, &moving}, ph, scanner, o).grid;
  ASSERT_GT(common.size(), own.size());  // the rotating scan's k needs a finer grid
  for (int a = 0; a < 3; ++a) EXPECT_LE(common.spacing_mm[a], own.spacing_mm[a] * (1 + 1e-12)) << a;
  o.accuracy.fine_grid = common;
  EngineStats st;
  const KSpace ks = simulate(still, ph, scanner, o, &st);
  EXPECT_EQ(st.fine_n, common.n);
  EngineOptions direct = o;
  direct.accuracy.fine_grid.reset();
  const seqsim_test::Err e = rel_error(
      ks.data, direct_on(still, detail::lines_of_all({&still, &moving}), ph, direct).data);
  EXPECT_LE(e.norm, 1e-3) << e.norm;
}

TEST(FineGrid, TooCoarseOrTooSmallAGridIsRefusedWithOneLine) {
  const ScanPlan plan = sweep(false);
  const phantoms::Phantom ph = phantoms::make_phantom("ellipsoids");
  const auto scanner = phantoms::ScannerGeometry::defaults(8);
  EngineOptions o = options("coils", 2);
  const phantoms::Grid3 need = common_grid({&plan}, ph, scanner, o).grid;
  auto refused = [&](const phantoms::Grid3& g, const std::string& why) {
    o.accuracy.fine_grid = g;
    try {
      simulate(plan, ph, scanner, o);
      ADD_FAILURE() << "accepted: " << why;
    } catch (const Error& e) {
      const std::string m = e.what();
      EXPECT_NE(m.find(why), std::string::npos) << m;
      EXPECT_EQ(m.find('\n'), std::string::npos) << m;
    }
  };
  phantoms::Grid3 coarse = need;
  coarse.spacing_mm.x() *= 1.1;
  refused(coarse, "coarser than");
  phantoms::Grid3 small = need;
  small.n[2] -= 4;
  refused(small, "the object needs");
}
