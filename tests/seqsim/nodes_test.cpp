// Time nodes: scanner-frame weights at a few poses along time, interpolated linearly in time
// between them, against direct summation with the exact pose per line; cancellation.
#include <gtest/gtest.h>

#include <atomic>

#include "direct_util.hpp"

using namespace pmc;
using namespace pmc::seqsim;
using seqsim_test::direct_reference;
using seqsim_test::tiny;
using seqsim_test::versus;

namespace {

// A new pose every line: rotation angle(f)·axis about an oblique axis and a translation, f = tr/n.
template <typename Angle>
ScanPlan moving(const Protocol& p, Angle angle_deg) {
  ScanPlan plan = plan_fixed(p, {}, Eigen::Matrix3d::Identity(), Eigen::Vector3d(3, -4, 2));
  const double n = double(plan.lines.size());
  for (auto& l : plan.lines) {
    const double f = l.tr / n, a = angle_deg(f);
    l.pose.q_scanner_from_object = Eigen::Quaterniond(
        Eigen::AngleAxisd(a * M_PI / 180, Eigen::Vector3d(1, 2, 3).normalized()));
    l.pose.d_mm = Eigen::Vector3d(0.25 * a, 0, -0.15 * a);
  }
  return plan;
}

ScanPlan sweep(const Protocol& p) {  // 0 → 8°, 0 → 2.3 mm at constant rate
  return moving(p, [](double f) { return 8.0 * f; });
}

EngineOptions coils_only() {
  EngineOptions o;
  o.physics.effects = Effects::parse("coils");
  o.physics.n_coils = 4;
  o.accuracy.max_spacing_mm = 4;
  return o;
}

int nodes_of(const ScanPlan& plan, const phantoms::Phantom& ph, const EngineOptions& o) {
  EngineStats st;
  simulate(plan, ph, phantoms::ScannerGeometry::defaults(8), o, &st);
  return st.n_nodes;
}

}  // namespace

TEST(TimeNodes, CoilsAgainstDirectSummationWithContinuousMotion) {
  const ScanPlan plan = sweep(tiny());
  const phantoms::Phantom ph = phantoms::make_phantom("ellipsoids");
  EngineOptions o = coils_only();
  const KSpace ref = direct_reference(plan, ph, o);
  const EngineOptions defaults;
  for (double spacing : {8.0, 4.0, 3.0, 2.0, 1.0, 0.5}) {
    o.accuracy.node_rotation_deg = spacing;
    o.accuracy.node_translation_mm =
        spacing * defaults.accuracy.node_translation_mm / defaults.accuracy.node_rotation_deg;
    const auto e = versus(ref, plan, ph, o);
    std::printf(
        "coils, sweep 0-8 deg, node spacing %.2f deg / %.2f mm: %d nodes, normwise %.2e, max "
        "%.2e\n",
        spacing, o.accuracy.node_translation_mm, nodes_of(plan, ph, o), e.norm, e.max);
    if (spacing == defaults.accuracy.node_rotation_deg) {
      EXPECT_LE(e.norm, 1e-3);
    }
  }
}

TEST(TimeNodes, CoilsAgainstDirectSummationWithOscillation) {
  // Three periods of ±1.5°: the turning points are where linear interpolation would cut corners.
  const ScanPlan plan = moving(tiny(), [](double f) { return 1.5 * std::sin(6 * M_PI * f); });
  const phantoms::Phantom ph = phantoms::make_phantom("ellipsoids");
  EngineOptions o = coils_only();
  const KSpace ref = direct_reference(plan, ph, o);
  const EngineOptions defaults;
  for (double tol : {0.4, 0.2, 0.1, 0.05}) {
    o.accuracy.node_tolerance_deg = tol;
    o.accuracy.node_tolerance_mm =
        tol * defaults.accuracy.node_tolerance_mm / defaults.accuracy.node_tolerance_deg;
    const auto e = versus(ref, plan, ph, o);
    std::printf(
        "coils, oscillation 3 x +-1.5 deg, node tolerance %.2f deg / %.2f mm: %d nodes, normwise "
        "%.2e, max %.2e\n",
        tol, o.accuracy.node_tolerance_mm, nodes_of(plan, ph, o), e.norm, e.max);
    if (tol == defaults.accuracy.node_tolerance_deg) {
      EXPECT_LE(e.norm, 1e-3);
    }
  }
}

TEST(TimeNodes, B0AndCoilsAgainstDirectSummationWithContinuousMotion) {
  const ScanPlan plan = sweep(tiny());
  const phantoms::Phantom ph = phantoms::make_phantom("pineapple");
  EngineOptions o;
  o.physics.effects = Effects::parse("b0,t2star,coils,b1,slab");
  o.physics.n_coils = 2;
  o.accuracy.max_spacing_mm = 3;
  const KSpace ref = direct_reference(plan, ph, o);
  const EngineOptions defaults;
  for (double spacing : {4.0, 3.0, 2.0}) {
    o.accuracy.node_rotation_deg = spacing;
    o.accuracy.node_translation_mm =
        spacing * defaults.accuracy.node_translation_mm / defaults.accuracy.node_rotation_deg;
    const auto e = versus(ref, plan, ph, o);
    std::printf(
        "all but noise, sweep 0-8 deg, node spacing %.2f deg / %.2f mm: %d nodes, normwise %.2e, "
        "max %.2e\n",
        spacing, o.accuracy.node_translation_mm, nodes_of(plan, ph, o), e.norm, e.max);
    if (spacing == defaults.accuracy.node_rotation_deg) {
      EXPECT_LE(e.norm, 1e-2);
    }
  }
}

TEST(TimeNodes, StationaryScanIsOneNode) {
  const ScanPlan plan = plan_fixed(tiny(), {}, Eigen::Matrix3d::Identity());
  EXPECT_EQ(nodes_of(plan, phantoms::make_phantom("ellipsoids"), coils_only()), 1);
}

TEST(TimeNodes, CancelledScanKeepsItsCompleteLinesBitIdentical) {
  const ScanPlan plan = sweep(tiny());
  const phantoms::Phantom ph = phantoms::make_phantom("ellipsoids");
  const auto scanner = phantoms::ScannerGeometry::defaults(8);
  EngineOptions o = coils_only();
  o.physics.effects.noise = true;
  o.accuracy.node_rotation_deg = 0.5;  // several nodes
  const KSpace full = simulate(plan, ph, scanner, o);
  EXPECT_EQ(full.n_lines_complete, full.n_lines);
  std::atomic<bool> cancel{false};
  int reported = -1, calls = 0;
  o.hooks.cancel = &cancel;
  o.hooks.lines_done = [&](int lines) {
    reported = lines;
    if (++calls == 2) cancel = true;  // after the second node
  };
  const KSpace part = simulate(plan, ph, scanner, o);
  ASSERT_EQ(calls, 2);
  EXPECT_EQ(part.n_lines_complete, reported);
  ASSERT_GT(part.n_lines_complete, 1);
  ASSERT_LT(part.n_lines_complete, part.n_lines);
  seqsim_test::expect_complete_lines_of(part, full);
}

TEST(TimeNodes, CancelWithinTheSingleNodeOfAStationaryScan) {
  Protocol p = tiny();
  p.matrix = {24, 32, 12};  // 384 lines: more than one gather block of the node
  p.voxel_mm = {8, 5, 10.67};
  p.validate("test");
  const ScanPlan plan = plan_fixed(p, {}, Eigen::Matrix3d::Identity());
  const phantoms::Phantom ph = phantoms::make_phantom("ellipsoids");
  const auto scanner = phantoms::ScannerGeometry::defaults(8);
  EngineOptions o = coils_only();
  const KSpace full = simulate(plan, ph, scanner, o);
  std::atomic<bool> cancel{false};
  o.hooks.cancel = &cancel;
  o.hooks.lines_done = [&](int) { cancel = true; };
  const KSpace part = simulate(plan, ph, scanner, o);
  ASSERT_GT(part.n_lines_complete, 0);
  ASSERT_LT(part.n_lines_complete, part.n_lines);
  const size_t done = size_t(part.n_lines_complete) * size_t(part.n_coils) * size_t(part.n_samples);
  for (size_t i = 0; i < part.data.size(); ++i)
    ASSERT_EQ(part.data[i], i < done ? full.data[i] : std::complex<float>());
}
