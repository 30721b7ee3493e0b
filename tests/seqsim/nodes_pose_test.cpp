// Time nodes by pose (the default) against the earlier time rule, both against direct summation
// with the exact pose per line: a min-jerk move along one geodesic, an oscillation about one axis
// (within the node spacing) and a 3-axis tremor.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <functional>
#include <vector>

#include "direct_util.hpp"
#include "time_nodes.hpp"

using namespace pmc;
using namespace pmc::seqsim;
using seqsim_test::direct_reference;
using seqsim_test::tiny;
using seqsim_test::versus;

namespace {

const Eigen::Vector3d kAxis = Eigen::Vector3d(1, 2, 3).normalized();
// Along the rotation about kAxis: the pose path stays one straight line (a geodesic).
const Eigen::Matrix3d kAlongAxis = Eigen::Vector3d(0.25, 0, -0.15) * kAxis.transpose();

// A new pose every line: rotation vector r = rot_deg(f) (degrees), translation mm_per_deg·r, f =
// tr/n.
ScanPlan moving(const Protocol& p, const std::function<Eigen::Vector3d(double)>& rot_deg,
                const Eigen::Matrix3d& mm_per_deg = kAlongAxis) {
  ScanPlan plan = plan_fixed(p, {}, Eigen::Matrix3d::Identity(), Eigen::Vector3d(3, -4, 2));
  const double n = double(plan.lines.size());
  for (auto& l : plan.lines) {
    const Eigen::Vector3d r_deg = rot_deg(l.tr / n);
    const double a = r_deg.norm() * M_PI / 180;
    l.pose.q_scanner_from_object =
        a > 0 ? Eigen::Quaterniond(Eigen::AngleAxisd(a, r_deg.normalized()))
              : Eigen::Quaterniond::Identity();
    l.pose.d_mm = mm_per_deg * r_deg;
  }
  return plan;
}

EngineOptions coils_only(NodeInterpolation how) {
  EngineOptions o;
  o.physics.effects = Effects::parse("coils");
  o.physics.n_coils = 4;
  o.accuracy.max_spacing_mm = 4;
  o.accuracy.node_interpolation = how;
  return o;
}

// The engine's plan of `plan` (its nodes: the pose's; coils only, so the phantom does not matter).
EnginePlan plan_of(const ScanPlan& plan, const EngineOptions& o) {
  static const phantoms::Phantom ph = phantoms::make_phantom("ellipsoids");
  static const phantoms::ScannerGeometry scanner = phantoms::ScannerGeometry::defaults(4);
  return make_engine_plan({&plan}, ph, scanner, o);
}

struct NodeRun {
  int nodes;
  seqsim_test::Err err;
};

NodeRun run_rule(const ScanPlan& plan, const phantoms::Phantom& ph, const KSpace& ref,
                 const EngineOptions& o) {
  return {plan_of(plan, o).nodes(), versus(ref, plan, ph, o)};
}

// Pose rule against time rule at the defaults: fewer nodes, error within the limit and no worse.
void compare_rules(const char* what, const ScanPlan& plan) {
  const phantoms::Phantom ph = phantoms::make_phantom("ellipsoids");
  const KSpace ref = direct_reference(plan, ph, coils_only(NodeInterpolation::pose));
  const NodeRun pose = run_rule(plan, ph, ref, coils_only(NodeInterpolation::pose)),
                time = run_rule(plan, ph, ref, coils_only(NodeInterpolation::time));
  std::printf(
      "coils, %s, default nodes: pose rule %d nodes, normwise %.2e, max %.2e; time rule %d nodes, "
      "%.2e, %.2e\n",
      what, pose.nodes, pose.err.norm, pose.err.max, time.nodes, time.err.norm, time.err.max);
  EXPECT_LT(pose.nodes, time.nodes);
  EXPECT_LE(pose.err.norm, 1e-3);
  EXPECT_LE(pose.err.norm, time.err.norm * 1.05);
}

}  // namespace

TEST(PoseNodes, MinJerkMoveNeedsNodesOnlyBySpacing) {
  // Hold, a 6° min-jerk move (with a proportional translation) over the middle 60 %, hold.
  const ScanPlan plan = moving(tiny(), [](double f) {
    const double t = std::clamp((f - 0.2) / 0.6, 0.0, 1.0);
    return Eigen::Vector3d(6.0 * t * t * t * (10 + t * (-15 + 6 * t)) * kAxis);
  });
  compare_rules("min-jerk move 0-6 deg", plan);
  const phantoms::Phantom ph = phantoms::make_phantom("ellipsoids");
  EngineOptions o = coils_only(NodeInterpolation::pose);
  const KSpace ref = direct_reference(plan, ph, o);
  const EngineOptions defaults;
  for (double spacing :
       {6.0, 4.0, 3.0, 2.0, 1.0}) {  // the error against the spacing (no assertion)
    o.accuracy.node_rotation_deg = spacing;
    o.accuracy.node_translation_mm =
        spacing * defaults.accuracy.node_translation_mm / defaults.accuracy.node_rotation_deg;
    const NodeRun r = run_rule(plan, ph, ref, o);
    std::printf(
        "coils, min-jerk move 0-6 deg, node spacing %.2f deg / %.2f mm: %d nodes, normwise %.2e, "
        "max %.2e\n",
        spacing, o.accuracy.node_translation_mm, r.nodes, r.err.norm, r.err.max);
  }
  // First and last line and one node per 2° of the move: 3 by the angle, 4 on these discrete lines
  // (the nodes land at 1.86°, 3.77°, 5.71°); none at the ramps' ends.
  EXPECT_LE(plan_of(plan, coils_only(NodeInterpolation::pose)).nodes(), 6);
  // The holds (the first and last 20 % of the lines) sit at the first and the last node's pose:
  // each of their lines is gathered from that node alone (the error above is with this in place).
  const EnginePlan nodes = plan_of(plan, coils_only(NodeInterpolation::pose));
  const long lines = long(plan.lines.size()), both = 2 * lines - long(nodes.nodes());
  std::printf("min-jerk move: %ld line gathers of %ld if every line took both nodes\n",
              nodes.gathered_lines, both);
  EXPECT_LE(nodes.gathered_lines, both - long(0.35 * double(lines)));
  EXPECT_GE(nodes.gathered_lines, lines);
}

TEST(PoseNodes, OneAxisOscillationNeedsNodesOnlyAtItsTurningPoints) {
  // Three periods of ±0.8° (within the 2° spacing): 6 turning points.
  const ScanPlan plan = moving(
      tiny(), [](double f) { return Eigen::Vector3d(0.8 * std::sin(6 * M_PI * f) * kAxis); });
  compare_rules("oscillation 3 x +-0.8 deg about one axis", plan);
  EXPECT_LE(plan_of(plan, coils_only(NodeInterpolation::pose)).nodes(), 8);
}

TEST(PoseNodes, TremorAboutThreeAxesAgainstDirectSummation) {
  // Off the segments between nodes: the tolerance bounds the miss. Three sinusoids about three
  // axes.
  const ScanPlan plan = moving(
      tiny(),
      [](double f) {
        return Eigen::Vector3d(0.3 * std::sin(2 * M_PI * 4.3 * f) * Eigen::Vector3d(1, 0, 0) +
                               0.3 * std::sin(2 * M_PI * 5.1 * f + 1) * Eigen::Vector3d(0, 1, 0) +
                               0.3 * std::sin(2 * M_PI * 6.7 * f + 2) * Eigen::Vector3d(0, 0, 1));
      },
      0.1 * Eigen::Matrix3d::Identity());
  const phantoms::Phantom ph = phantoms::make_phantom("ellipsoids");
  EngineOptions o = coils_only(NodeInterpolation::pose);
  const KSpace ref = direct_reference(plan, ph, o);
  const EngineOptions defaults;
  for (double tol : {0.8, 0.4, 0.2, 0.1, 0.05}) {
    o.accuracy.node_tolerance_deg = tol;
    o.accuracy.node_tolerance_mm =
        tol * defaults.accuracy.node_tolerance_mm / defaults.accuracy.node_tolerance_deg;
    const NodeRun r = run_rule(plan, ph, ref, o);
    std::printf(
        "coils, tremor 3 x 0.3 deg, node tolerance %.2f deg / %.3f mm: %d nodes, normwise %.2e, "
        "max %.2e\n",
        tol, o.accuracy.node_tolerance_mm, r.nodes, r.err.norm, r.err.max);
    if (tol == defaults.accuracy.node_tolerance_deg) {
      EXPECT_LE(r.err.norm, 1e-3);
    }
  }
}

TEST(PoseNodes, RevisitedPosesReuseTheirNodes) {
  // ±6° about one axis (twice the node spacing): four periods of 24 lines each revisit the first
  // period's poses exactly; 4.3 periods revisit them between lines.
  const phantoms::Phantom ph = phantoms::make_phantom("ellipsoids");
  for (double periods : {4.0, 4.3}) {
    const ScanPlan plan = moving(tiny(), [&](double f) {
      return Eigen::Vector3d(6.0 * std::sin(2 * M_PI * periods * f) * kAxis);
    });
    EngineOptions o = coils_only(NodeInterpolation::pose);
    const KSpace ref = direct_reference(plan, ph, o);
    const NodeRun reuse = run_rule(plan, ph, ref, o);
    o.accuracy.node_reuse = false;
    const NodeRun path = run_rule(plan, ph, ref, o);
    std::printf(
        "coils, %.1f periods of +-6 deg about one axis: reuse %d nodes, normwise %.2e, max %.2e; "
        "a node wherever the path needs one: %d nodes, %.2e, %.2e\n",
        periods, reuse.nodes, reuse.err.norm, reuse.err.max, path.nodes, path.err.norm,
        path.err.max);
    EXPECT_LE(reuse.err.norm, 1e-3);
    EXPECT_LE(reuse.err.norm, 2 * path.err.norm + 1e-4);
    if (periods == 4.0) {
      // The first period's nodes serve the other three.
      const ScanPlan first = moving(tiny(), [&](double f) {
        return Eigen::Vector3d(6.0 * std::sin(2 * M_PI * periods * std::min(f, 0.25)) * kAxis);
      });
      EXPECT_LE(reuse.nodes, plan_of(first, coils_only(NodeInterpolation::pose)).nodes() + 1);
      EXPECT_GE(path.nodes, 3 * reuse.nodes);
    } else {
      EXPECT_LT(reuse.nodes, path.nodes);
    }
  }
}

TEST(PoseNodes, CancelledRevisitingScanKeepsItsCompleteLinesBitIdentical) {
  // With reuse a line is final once every weight set it takes is done: a cancel returns those
  // lines as the full run has them, and zeros after them.
  const ScanPlan plan = moving(
      tiny(), [](double f) { return Eigen::Vector3d(6.0 * std::sin(2 * M_PI * 4.0 * f) * kAxis); });
  const phantoms::Phantom ph = phantoms::make_phantom("ellipsoids");
  const auto scanner = phantoms::ScannerGeometry::defaults(8);
  EngineOptions o = coils_only(NodeInterpolation::pose);
  const KSpace full = simulate(plan, ph, scanner, o);
  ASSERT_EQ(full.n_lines_complete, full.n_lines);
  std::atomic<bool> cancel{false};
  std::vector<int> reported;
  o.hooks.cancel = &cancel;
  o.hooks.lines_done = [&](int lines) {
    reported.push_back(lines);
    if (lines > 1) cancel = true;
  };
  const KSpace part = simulate(plan, ph, scanner, o);
  ASSERT_FALSE(reported.empty());
  for (size_t k = 1; k < reported.size(); ++k) EXPECT_GT(reported[k], reported[k - 1]);
  EXPECT_EQ(part.n_lines_complete, reported.back());
  ASSERT_GT(part.n_lines_complete, 1);
  ASSERT_LT(part.n_lines_complete, part.n_lines);
  seqsim_test::expect_complete_lines_of(part, full);
}

TEST(PoseNodes, EveryLineTakesItsWeightSetsWithSharesSummingToOne) {
  // Over the sets a line is gathered from, its shares sum to 1, and the sets' frames are nodes'.
  for (double periods : {1.0, 4.0, 4.3}) {
    const ScanPlan plan = moving(tiny(), [&](double f) {
      return Eigen::Vector3d(6.0 * std::sin(2 * M_PI * periods * f) * kAxis);
    });
    const EngineOptions o = coils_only(NodeInterpolation::pose);
    const detail::TimeNodes nodes = detail::make_time_nodes(plan, detail::node_rule(o), true);
    const int n = int(plan.lines.size()), sets = detail::weight_sets(nodes);
    std::vector<double> sum(size_t(n), 0.0);
    for (int q = 0; q < sets; ++q) {
      ASSERT_FALSE(detail::nodes_of_set(nodes, q).empty()) << q;
      for (const detail::LineWeight& w : detail::set_lines(nodes, n, q)) {
        EXPECT_GT(w.weight, 0.0);
        sum[size_t(w.line)] += w.weight;
      }
    }
    for (int l = 0; l < n; ++l) EXPECT_NEAR(sum[size_t(l)], 1.0, 1e-12) << "line " << l;
    const std::vector<int> done = detail::lines_done_after(nodes, n);
    EXPECT_EQ(done.back(), n);
    for (size_t q = 1; q < done.size(); ++q) EXPECT_GE(done[q], done[q - 1]);
  }
}
