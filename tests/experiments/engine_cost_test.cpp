// The cost model reads the engine's plan: with spin history it adds the history's pass, which grows
// with the plan's nodes; without it nothing changes.
#include <gtest/gtest.h>

#include "experiments/engine_cost.hpp"
#include "pmc/phantoms/motion.hpp"
#include "pmc/phantoms/phantom.hpp"
#include "pmc/phantoms/scanner.hpp"
#include "pmc/seqsim/orientation.hpp"
#include "pmc/seqsim/protocol.hpp"
#include "pmc/seqsim/scan_plan.hpp"

using namespace pmc;

namespace {
seqsim::EnginePlan plan_of(const char* motion, const char* effects) {
  static const auto protocol = seqsim::preset_protocol("quick");
  static const auto phantom = phantoms::make_phantom("pineapple");
  static const auto scanner = phantoms::ScannerGeometry::defaults(8);
  const phantoms::Trajectory truth = phantoms::make_scenario(motion, 8.0);
  auto none = seqsim::make_no_correction();
  const seqsim::ScanPlan plan = seqsim::plan_scan(protocol, truth, *none);
  seqsim::EngineOptions o;
  o.physics.effects = seqsim::Effects::parse(effects);
  o.accuracy.node_reuse = false;  // as with spin history, which keeps a node wherever needed
  return seqsim::make_engine_plan({&plan}, phantom, scanner, o);
}
}  // namespace

TEST(EngineCost, SpinHistoryAddsItsPassGrowingWithTheNodes) {
  const char* without = "coils,b0,b1,slab,noise,t2star";
  const seqsim::EnginePlan still = plan_of("stationary", "all"),
                           moving = plan_of("fig9-moderate", "all"),
                           moving_without = plan_of("fig9-moderate", without);
  ASSERT_TRUE(still.history);
  ASSERT_FALSE(moving_without.history);
  ASSERT_GT(moving.nodes(), still.nodes());
  const auto c_still = experiments::estimate_cost(still), c = experiments::estimate_cost(moving),
             c0 = experiments::estimate_cost(moving_without);
  EXPECT_EQ(c0.history_s, 0.0);
  EXPECT_GT(c_still.history_s, 0.0);  // a still scan still places and runs its history
  EXPECT_GT(c.history_s / moving.fine_voxels(), c_still.history_s / still.fine_voxels());
  // The rest of the estimate is the plan's, with or without the history.
  EXPECT_EQ(c.fft_fill_s, c0.fft_fill_s);
  EXPECT_DOUBLE_EQ(c.total_s(), c0.total_s() + c.history_s);
}
