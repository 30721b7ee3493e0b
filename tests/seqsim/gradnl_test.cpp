// Gradient nonlinearity (effect gradnl) in the production engine: against direct summation with the
// displaced encoding positions (stationary and moving), the warp seen in the reconstructed image,
// and the CLI's opt-in.
#include <gtest/gtest.h>

#include <cstdio>

#include "direct_util.hpp"

using namespace pmc;
using namespace pmc::seqsim;
using seqsim_test::Err;
using seqsim_test::rel_error;

namespace {

// 5 mm at 100 mm (2.5× the scanner default) so that the effect is large against the error limit.
phantoms::ScannerGeometry strong_gradnl() {
  auto s = phantoms::ScannerGeometry::defaults(8);
  s.gradnl_strength = 5.0;
  return s;
}

KSpace direct(const ScanPlan& plan, const phantoms::Phantom& ph,
              const phantoms::ScannerGeometry& scanner, const EngineOptions& o) {
  FineObject obj = build_fine_object(plan, ph, o, choose_fine_grid(plan, ph, o));
  const int channels = o.physics.effects.coils ? o.physics.n_coils : 1;
  VoxelPhysics exact(obj, ph, scanner, plan.protocol, o.physics.effects, channels, plan.centre_mm,
                     0.0, 2);
  obj.df_ref_hz = mean_object_field_hz(obj, exact.frame(plan.lines.front().pose).b_object,
                                       scanner.larmor_hz_per_ppm());
  return simulate_direct(plan, exact, 2);
}

// A new pose every line: 0 → 6° about an oblique axis through an off-centre pivot, with a drift.
ScanPlan rotating(const Protocol& p) {
  ScanPlan plan = plan_fixed(p, {}, Eigen::Matrix3d::Identity(), Eigen::Vector3d(3, -4, 2));
  const double n = double(plan.lines.size());
  for (auto& l : plan.lines) {
    const double a = 6.0 * l.tr / n + 20.0;  // a rotated pose, moving
    l.pose.q_scanner_from_object = Eigen::Quaterniond(
        Eigen::AngleAxisd(a * M_PI / 180, Eigen::Vector3d(1, 2, 3).normalized()));
    l.pose.d_mm = Eigen::Vector3d(0.2 * a, 0, -0.1 * a);
  }
  return plan;
}

EngineOptions options(const std::string& effects) {
  EngineOptions o;
  o.physics.effects = Effects::parse(effects);
  o.physics.n_coils = 2;
  o.accuracy.supersample = 4;
  return o;
}

struct Case {
  Err with, without;  // production with gradnl, and without it, against the gradnl reference
  int nodes = 0;
};

Case compare(const ScanPlan& plan, const phantoms::Phantom& ph, const EngineOptions& o) {
  const auto scanner = strong_gradnl();
  const KSpace ref = direct(plan, ph, scanner, o);
  Case c;
  EngineStats st;
  c.with = rel_error(simulate(plan, ph, scanner, o, &st).data, ref.data);
  c.nodes = st.n_nodes;
  EngineOptions off = o;
  off.physics.effects.gradnl = false;
  c.without = rel_error(simulate(plan, ph, scanner, off).data, ref.data);
  return c;
}

void report(const char* what, const Case& c) {
  std::printf(
      "gradnl %s: %d node(s), production vs direct normwise %.2e, max %.2e; without gradnl %.2e, "
      "max %.2e\n",
      what, c.nodes, c.with.norm, c.with.max, c.without.norm, c.without.max);
}

}  // namespace

// Error limit 1e-2 normwise (the B0 effect tests' limit; gradnl moves signal like B0 does): the
// production path rasterises the warped cells analytically while the reference moves the regular
// cells as points, so they differ by the raster's partial-volume error (~1e-3 at h = 2 mm,
// docs/engine.md) plus the coil table (5e-4) and the node interpolation. The effect itself must be
// ≥ 10× that.
TEST(Gradnl, StationaryAgainstDirectSummation) {
  const ScanPlan plan = plan_fixed(seqsim_test::tiny(), {}, Eigen::Matrix3d::Identity());
  const Case c = compare(plan, phantoms::make_phantom("ellipsoids"), options("coils,gradnl"));
  report("ellipsoids, stationary, coils", c);
  EXPECT_EQ(c.nodes, 1);
  EXPECT_LE(c.with.norm, 1e-2);
  EXPECT_LE(c.with.max, 1e-2);
  EXPECT_GE(c.without.norm, 10 * c.with.norm);
}

TEST(Gradnl, RotatedMovingScanAgainstDirectSummation) {
  const ScanPlan plan = rotating(seqsim_test::tiny());
  const Case c = compare(plan, phantoms::make_phantom("ellipsoids"), options("coils,gradnl"));
  report("ellipsoids, 20-26 deg sweep, coils", c);
  EXPECT_GT(c.nodes, 1);
  EXPECT_LE(c.with.norm, 1e-2);
  EXPECT_LE(c.with.max, 1e-2);
  EXPECT_GE(c.without.norm, 10 * c.with.norm);
}

TEST(Gradnl, PineappleWithAllEffectsButB0AgainstDirectSummation) {
  // Painter phantom with texture; labels (T2*, B1 ratio) at the pulled-back centre; slab and B1 at
  // the true position.
  const ScanPlan plan = rotating(seqsim_test::tiny());
  EngineOptions o = options("coils,b1,slab,t2star,gradnl");
  o.accuracy.supersample = 3;
  const Case c = compare(plan, phantoms::make_phantom("pineapple"), o);
  report("pineapple, 20-26 deg sweep, coils,b1,slab,t2star", c);
  EXPECT_LE(c.with.norm, 1e-2);
  EXPECT_GE(c.without.norm, 10 * c.with.norm);
}

// With b0 the comparison is limited by B0's own quadrature error, not by the warp: the field varies
// by hundreds of Hz within a 2 mm cell next to the air cavities, and gradnl necessarily samples it
// at other points than the reference's cells. The control moves the production's nodes without
// gradnl (fine spacing 1.9 instead of 2 mm): that alone differs from the reference by ~2.4e-2;
// gradnl must stay within it (measured 1.3e-2).
TEST(Gradnl, PineappleWithB0IsAtTheB0QuadratureFloor) {
  const ScanPlan plan = plan_fixed(seqsim_test::tiny(), {}, Eigen::Matrix3d::Identity());
  const phantoms::Phantom ph = phantoms::make_phantom("pineapple");
  const auto scanner = phantoms::ScannerGeometry::defaults(8);  // the default 2 mm at 100 mm
  EngineOptions o = options("b0,gradnl");
  o.accuracy.supersample = 3;
  const KSpace ref = direct(plan, ph, scanner, o);
  const Err with = rel_error(simulate(plan, ph, scanner, o).data, ref.data);
  EngineOptions control = o;
  control.physics.effects.gradnl = false;
  const KSpace ref_off = direct(plan, ph, scanner, control);
  control.accuracy.max_spacing_mm = 1.9;
  const Err floor = rel_error(simulate(plan, ph, scanner, control).data, ref_off.data);
  std::printf(
      "gradnl pineapple, b0, stationary, 2 mm at 100 mm: production vs direct normwise %.2e, max "
      "%.2e; "
      "control without gradnl, nodes moved (h 1.9 vs 2 mm): %.2e, max %.2e\n",
      with.norm, with.max, floor.norm, floor.max);
  EXPECT_LE(with.norm, floor.norm);
}
