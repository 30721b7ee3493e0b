// The engine's plan (engine.hpp, EnginePlan): made without the physics, it is what execute() runs —
// the same fine grid, frame, path, segments and nodes (the spin history's own added on execution)
// — and executing it gives simulate()'s k-space bit for bit. Plans whose G differ while the slab
// reaches the object become parts, each equal to its plan simulated alone on the common grid.
#include <gtest/gtest.h>

#include <random>

#include "direct_util.hpp"
#include "pmc/core/error.hpp"
#include "time_nodes.hpp"  // detail::slab_reaches_object

namespace {

using namespace seqsim_test;

struct PlanCase {
  const char* what;
  ScanPlan plan;
  EngineOptions options;
};

Protocol thin_slab() {
  Protocol p = tiny();
  p.slab_mm = 40;  // the ellipsoids reach past it
  p.validate("test");
  return p;
}

ScanPlan held_rotated() {
  phantoms::Pose pose;
  pose.q_scanner_from_object =
      Eigen::Quaterniond(Eigen::AngleAxisd(25 * M_PI / 180, Eigen::Vector3d(0, 1, 1).normalized()));
  return plan_fixed(tiny(), pose, Eigen::Matrix3d::Identity(), Eigen::Vector3d(3, -4, 2));
}

ScanPlan z_ramp(const Protocol& p) {  // 6 mm along z over the middle third of the lines, held
  ScanPlan plan = plan_fixed(p, {}, Eigen::Matrix3d::Identity());
  const double n = double(plan.lines.size());
  for (auto& l : plan.lines)
    l.pose.d_mm = Eigen::Vector3d(0, 0, 6 * std::clamp(3 * l.tr / n - 1, 0.0, 1.0));
  return plan;
}

std::vector<PlanCase> cases() {
  const Eigen::Vector3d axis = Eigen::Vector3d(0.3, -0.5, 0.8).normalized();
  EngineOptions bake = small_case("coils,b0,t2star", 2);
  bake.accuracy.bake_static_pose = true;
  bake.accuracy.grid_factor =
      7;  // so that k, not the spacing cap, sets the fine spacing (bake_test.cpp)
  bake.accuracy.max_spacing_mm = 8;
  return {
      {"still, coils", plan_fixed(tiny(), {}, Eigen::Matrix3d::Identity()), small_case("coils", 2)},
      {"sweep uncorrected, all", oblique_sweep(4, axis, Eigen::Vector3d(0.1, 0, 0), false),
       small_case("coils,b0,b1,slab,t2star", 2)},
      {"sweep corrected (separable)", oblique_sweep(4, axis, Eigen::Vector3d(0.1, 0, 0), true),
       small_case("coils,b0,t2star", 2)},
      {"held rotated, baked", held_rotated(), bake},
      {"thin slab, z ramp, spin history", z_ramp(thin_slab()),
       small_case("coils,b1,slab,spinhistory", 2)},
  };
}

TEST(EnginePlan, IsWhatTheEngineExecutes) {
  const phantoms::Phantom ph = phantoms::make_phantom("ellipsoids");
  const auto scanner = phantoms::ScannerGeometry::defaults(8);
  bool some_baked = false, some_separable = false, some_history = false;
  for (const PlanCase& c : cases()) {
    const EnginePlan plan = make_engine_plan({&c.plan}, ph, scanner, c.options);
    EngineStats st;
    const KSpace ks = std::move(execute(plan, &st).front());
    EXPECT_EQ(plan.n_plans, 1) << c.what;
    EXPECT_EQ(plan.lines, int(c.plan.lines.size())) << c.what;
    EXPECT_EQ(st.fine_n, plan.grid.n) << c.what;
    EXPECT_EQ(st.pose_baked, plan.baked) << c.what;
    EXPECT_EQ(st.separable, plan.separable) << c.what;
    EXPECT_EQ(st.segments, plan.segments) << c.what;
    EXPECT_EQ(ks.n_coils, plan.channels) << c.what;
    EXPECT_EQ(st.n_nodes, plan.nodes() + st.history_nodes) << c.what;
    EXPECT_EQ(plan.history, st.history_nodes > 0 || c.options.physics.effects.spinhistory)
        << c.what;
    if (!plan.separable) {
      EXPECT_EQ(st.oversampled_n, plan.oversampled_n) << c.what;
      EXPECT_EQ(st.n_chunks, plan.chunks.n_chunks()) << c.what;
    }
    // Every line is gathered from one node or two.
    EXPECT_GE(plan.gathered_lines, plan.lines) << c.what;
    EXPECT_LE(plan.gathered_lines, 2L * plan.lines) << c.what;
    EXPECT_TRUE(ks.data == simulate(c.plan, ph, scanner, c.options).data) << c.what;
    some_baked |= plan.baked, some_separable |= plan.separable;
    some_history |= st.history_nodes > 0;
  }
  EXPECT_TRUE(some_baked);
  EXPECT_TRUE(some_separable);
  EXPECT_TRUE(some_history);
}

TEST(EnginePlan, PlansWhoseGDifferUnderAThinSlabArePartsOnTheCommonGrid) {
  const phantoms::Phantom ph = phantoms::make_phantom("ellipsoids");
  const auto scanner = phantoms::ScannerGeometry::defaults(8);
  ScanPlan uncorrected = plan_fixed(thin_slab(), {}, Eigen::Matrix3d::Identity());
  const double n = double(uncorrected.lines.size());
  for (auto& l : uncorrected.lines)
    l.pose.q_scanner_from_object =
        Eigen::Quaterniond(Eigen::AngleAxisd(6 * M_PI / 180 * l.tr / n, Eigen::Vector3d::UnitX()));
  ScanPlan corrected = uncorrected;
  for (auto& l : corrected.lines) l.G = l.pose.q_scanner_from_object.toRotationMatrix();
  const EngineOptions o = small_case("coils,slab", 2);
  const EnginePlan plan = make_engine_plan({&corrected, &uncorrected}, ph, scanner, o);
  ASSERT_EQ(plan.parts.size(), 2u);
  EXPECT_TRUE(plan.slab_frame);
  EXPECT_EQ(plan.nodes(), plan.parts[0].nodes() + plan.parts[1].nodes());
  EngineStats st;
  const std::vector<KSpace> both = execute(plan, &st);
  EXPECT_EQ(st.n_nodes, plan.nodes());
  EngineOptions alone = o;
  alone.accuracy.fine_grid = plan.grid;
  EXPECT_TRUE(both[0].data == simulate(corrected, ph, scanner, alone).data);
  EXPECT_TRUE(both[1].data == simulate(uncorrected, ph, scanner, alone).data);
  // A slab wider than the object: the two share their nodes again.
  ScanPlan wide_c = corrected, wide_u = uncorrected;
  wide_c.protocol = wide_u.protocol = tiny();
  EXPECT_TRUE(make_engine_plan({&wide_c, &wide_u}, ph, scanner, o).parts.empty());
}

TEST(EnginePlan, BadOptionsAndUnsharablePlansAreRefused) {
  const phantoms::Phantom ph = phantoms::make_phantom("ellipsoids");
  const auto scanner = phantoms::ScannerGeometry::defaults(8);
  const ScanPlan still = plan_fixed(tiny(), {}, Eigen::Matrix3d::Identity());
  EngineOptions o = small_case("coils,noise", 2);
  o.physics.snr = -1;
  try {
    make_engine_plan({&still}, ph, scanner, o);
    ADD_FAILURE() << "snr -1 accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kBadInput);
    EXPECT_NE(std::string(e.what()).find("snr="), std::string::npos) << e.what();
  }
  const ScanPlan moved = oblique_sweep(2, Eigen::Vector3d::UnitZ(), Eigen::Vector3d::Zero(), false);
  EXPECT_THROW(make_engine_plan({&still, &moved}, ph, scanner, small_case("coils", 2)), Error);
  EXPECT_THROW(execute(EnginePlan{}), Error);
}

// Whether the slab reaches the object (the slab frame joins the nodes' pose): against the analytic
// support of a sphere, |n·x_S| + R > slab/2 − edge/2 − margin, with n = G·ẑ and x_S its posed
// centre, at random poses, slab directions and widths within ±0.5 mm of the boundary. A second,
// signal-free primitive far out must not count.
TEST(EnginePlan, SlabReachMatchesASpheresSupport) {
  phantoms::Phantom ph = phantoms::make_phantom("sphere");
  ph.primitives.front().centre_mm = Eigen::Vector3d(12, -7, 18);
  ph.primitives.front().semi_axes_mm = Eigen::Vector3d::Constant(30);
  phantoms::Primitive air = ph.primitives.front();
  air.tissue = 0;  // air: pd 0
  air.centre_mm = Eigen::Vector3d(0, 0, 400);
  ph.primitives.push_back(air);
  ASSERT_EQ(ph.tissues[0].pd, 0.0);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> unit(-1, 1);
  auto rotation = [&] {
    return Eigen::Quaterniond(Eigen::AngleAxisd(
        M_PI * unit(rng), Eigen::Vector3d(unit(rng), unit(rng), unit(rng)).normalized()));
  };
  const double margin = 2.0;
  int reached = 0, held = 0;
  for (int trial = 0; trial < 400; ++trial) {
    ScanPlan plan = plan_fixed(tiny(), {}, Eigen::Matrix3d::Identity(),
                               Eigen::Vector3d(unit(rng), unit(rng), unit(rng)) * 20);
    plan.lines.resize(1);
    LinePlan& l = plan.lines.front();
    l.pose.q_scanner_from_object = rotation();
    l.pose.d_mm = Eigen::Vector3d(unit(rng), unit(rng), unit(rng)) * 10;
    l.G = rotation().toRotationMatrix();
    const Eigen::Matrix3d A = l.pose.q_scanner_from_object.toRotationMatrix();
    const Eigen::Vector3d x_s =
        A * ph.primitives.front().centre_mm + plan.centre_mm - A * plan.centre_mm + l.pose.d_mm;
    const double extent = std::abs(l.G.col(2).dot(x_s)) + 30;
    const bool reach = trial % 2 == 0;  // the flat top 0.5 mm inside or outside the extent
    plan.protocol.slab_edge_mm = 4;
    plan.protocol.slab_mm = 2 * (extent + margin + (reach ? -0.5 : 0.5)) + 4;
    EXPECT_EQ(detail::slab_reaches_object({&plan}, ph, margin), reach) << trial;
    (reach ? reached : held) += 1;
  }
  EXPECT_EQ(reached, 200);
  EXPECT_EQ(held, 200);
}

}  // namespace
