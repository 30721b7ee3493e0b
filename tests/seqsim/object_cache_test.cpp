// EngineResources::object_cache (object_cache.hpp): a scan whose raster inputs equal an earlier
// one's reuses its fine object and coil table, and its k-space is bit for bit (==) the k-space of
// the same scan simulated without a cache; a scan with other inputs misses and is just as exact; a
// baked static pose bypasses the cache; gradient nonlinearity works on a cached object.
#include <gtest/gtest.h>

#include <thread>

#include "direct_util.hpp"
#include "pmc/seqsim/object_cache.hpp"

using namespace pmc;
using namespace pmc::seqsim;

namespace {

const Eigen::Vector3d kCentre(3, -4, 2);

// Two motions of tiny(): held at the identity, and swept 4° (other first pose: another centre
// frequency under b0, several time nodes under the pose-dependent effects).
ScanPlan still() {
  return plan_fixed(seqsim_test::tiny(), {}, Eigen::Matrix3d::Identity(), kCentre);
}
ScanPlan sweep() {
  ScanPlan plan = seqsim_test::oblique_sweep(4, Eigen::Vector3d(0.3, -0.5, 0.8).normalized(),
                                             Eigen::Vector3d(0.1, -0.05, 0.02), true);
  for (auto& l : plan.lines)  // a first pose other than still()'s
    l.pose.q_scanner_from_object =
        Eigen::Quaterniond(Eigen::AngleAxisd(0.02, Eigen::Vector3d::UnitX())) *
        l.pose.q_scanner_from_object;
  return plan;
}

struct Scan {
  KSpace ks;
  EngineStats stats;
};

Scan scan(const ScanPlan& plan, const phantoms::Phantom& ph,
          const phantoms::ScannerGeometry& scanner, const EngineOptions& o) {
  Scan r;
  r.ks = simulate(plan, ph, scanner, o, &r.stats);
  return r;
}

// The same scan without a cache, compared exactly.
bool same_as_uncached(const Scan& cached, const ScanPlan& plan, const phantoms::Phantom& ph,
                      const phantoms::ScannerGeometry& scanner, EngineOptions o) {
  o.resources.object_cache = nullptr;
  const KSpace fresh = simulate(plan, ph, scanner, o);
  return fresh.data == cached.ks.data && fresh.noise_sd == cached.ks.noise_sd;
}

// Options with a cache, on the grid both motions need together (as reproduce's common grids).
EngineOptions shared_grid(const char* effects, const phantoms::Phantom& ph,
                          const phantoms::ScannerGeometry& scanner) {
  EngineOptions o = seqsim_test::small_case(effects, 2);
  const ScanPlan a = still(), b = sweep();
  o.accuracy.fine_grid = common_grid({&a, &b}, ph, scanner, o).grid;
  o.resources.object_cache = std::make_shared<ObjectCache>();
  return o;
}

}  // namespace

TEST(ObjectCache, SecondScanOnTheSameGridReusesTheObjectBitForBit) {
  const phantoms::Phantom ph = phantoms::make_phantom("pineapple");
  const auto scanner = phantoms::ScannerGeometry::defaults(8);
  const EngineOptions o = shared_grid("all", ph, scanner);
  const ScanPlan a = still(), b = sweep();
  const Scan first = scan(a, ph, scanner, o);
  const Scan second = scan(b, ph, scanner, o);
  const Scan again = scan(a, ph, scanner, o);  // the cached object was not changed by `second`
  EXPECT_FALSE(first.stats.object_reused);
  EXPECT_TRUE(second.stats.object_reused);
  EXPECT_TRUE(again.stats.object_reused);
  EXPECT_GT(second.stats.n_nodes, 1);
  EXPECT_EQ(o.resources.object_cache->misses(), 1);
  EXPECT_EQ(o.resources.object_cache->hits(), 2);
  EXPECT_TRUE(same_as_uncached(first, a, ph, scanner, o));
  EXPECT_TRUE(same_as_uncached(second, b, ph, scanner, o));
  EXPECT_TRUE(same_as_uncached(again, a, ph, scanner, o));
  EXPECT_FALSE(first.ks.data == second.ks.data);  // the comparison can fail: the scans differ
}

// What the raster does not read — noise seed and SNR, time-node rule, readout segments — hits.
TEST(ObjectCache, OptionsTheRasterDoesNotReadStillHit) {
  const phantoms::Phantom ph = phantoms::make_phantom("pineapple");
  const auto scanner = phantoms::ScannerGeometry::defaults(8);
  EngineOptions o = shared_grid("all", ph, scanner);
  const ScanPlan b = sweep();
  scan(still(), ph, scanner, o);
  o.physics.seed = 7, o.physics.snr = 20, o.accuracy.node_rotation_deg = 2,
  o.accuracy.readout_segments = 3;
  const Scan other = scan(b, ph, scanner, o);
  EXPECT_TRUE(other.stats.object_reused);
  EXPECT_TRUE(same_as_uncached(other, b, ph, scanner, o));
}

// Each change of an input the raster reads misses, and the scan equals its uncached run.
TEST(ObjectCache, OtherRasterInputsMissAndStayExact) {
  const phantoms::Phantom ph = phantoms::make_phantom("pineapple");
  const auto scanner = phantoms::ScannerGeometry::defaults(8);
  const EngineOptions base = shared_grid("all", ph, scanner);
  const ScanPlan a = still();
  auto expect_miss = [&](const char* what, const ScanPlan& plan, const phantoms::Phantom& p,
                         const EngineOptions& o) {
    scan(a, ph, scanner, base);  // the entry: the base scan
    const Scan r = scan(plan, p, scanner, o);
    EXPECT_FALSE(r.stats.object_reused) << what;
    EXPECT_TRUE(same_as_uncached(r, plan, p, scanner, o)) << what;
  };
  ScanPlan te = a;
  te.protocol.te_ms += 1.0;
  te.protocol.validate("test");
  expect_miss("TE", te, ph, base);
  EngineOptions no_b0 = base;
  no_b0.physics.effects.b0 = false;
  expect_miss("effects without b0", a, ph, no_b0);
  EngineOptions finer = base;
  finer.accuracy.fine_grid.reset();
  finer.accuracy.max_spacing_mm = 3;
  expect_miss("grid", a, ph, finer);
  EngineOptions channels = base;
  channels.physics.n_coils = 3;
  expect_miss("channels", a, ph, channels);
  phantoms::Phantom other = ph;
  other.tissues[1].pd *= 0.9;
  expect_miss("phantom", a, other, base);
  EXPECT_EQ(base.resources.object_cache->hits(), 0);
}

// A baked static pose simulates a moved phantom: the cache is neither used nor replaced by it.
TEST(ObjectCache, BakedPoseBypassesTheCache) {
  const phantoms::Phantom ph = phantoms::make_phantom("pineapple");
  const auto scanner = phantoms::ScannerGeometry::defaults(8);
  EngineOptions o = seqsim_test::small_case("coils,b1,slab,b0,t2star", 2);
  o.accuracy.grid_factor = 7, o.accuracy.max_spacing_mm = 8,
  o.accuracy.supersample = 4;  // as bake_test: k sets the grid
  o.accuracy.bake_static_pose = true;
  o.resources.object_cache = std::make_shared<ObjectCache>();
  const phantoms::Pose pose{Eigen::Quaterniond(Eigen::AngleAxisd(
                                25 * M_PI / 180, Eigen::Vector3d(0.3, -0.5, 0.8).normalized())),
                            Eigen::Vector3d(1.5, -2.0, 0.7)};
  const ScanPlan held = plan_fixed(seqsim_test::tiny(), pose, Eigen::Matrix3d::Identity(), kCentre);
  const ScanPlan a = still();
  scan(a, ph, scanner, o);  // identity pose: nothing to bake, cached
  for (int k = 0; k < 2; ++k) {
    const Scan baked = scan(held, ph, scanner, o);
    EXPECT_TRUE(baked.stats.pose_baked);
    EXPECT_FALSE(baked.stats.object_reused);
    EXPECT_TRUE(same_as_uncached(baked, held, ph, scanner, o));
  }
  EXPECT_TRUE(scan(a, ph, scanner, o).stats.object_reused);  // the entry survived the baked scans
  EXPECT_EQ(o.resources.object_cache->misses(), 1);
}

TEST(ObjectCache, GradnlWorksOnACachedObject) {
  const phantoms::Phantom ph = phantoms::make_phantom("pineapple");
  auto scanner = phantoms::ScannerGeometry::defaults(8);
  scanner.gradnl_strength = 5.0;
  const EngineOptions o = shared_grid("all,gradnl", ph, scanner);
  const ScanPlan a = still(), b = sweep();
  const Scan first = scan(a, ph, scanner, o);
  const Scan second = scan(b, ph, scanner, o);
  EXPECT_TRUE(second.stats.object_reused);
  EXPECT_GT(second.stats.cpu_gradnl, 0);
  EXPECT_TRUE(same_as_uncached(first, a, ph, scanner, o));
  EXPECT_TRUE(same_as_uncached(second, b, ph, scanner, o));
}

// Scans on several threads with one cache: one builds the object, the others wait for it and reuse
// it.
TEST(ObjectCache, ConcurrentScansBuildOnce) {
  const phantoms::Phantom ph = phantoms::make_phantom("pineapple");
  const auto scanner = phantoms::ScannerGeometry::defaults(8);
  EngineOptions o = shared_grid("coils,b0,t2star", ph, scanner);
  o.resources.threads = 1;
  const ScanPlan plans[3] = {still(), sweep(), still()};
  Scan runs[3];
  std::vector<std::thread> pool;
  for (int i = 0; i < 3; ++i)
    pool.emplace_back([&, i] { runs[i] = scan(plans[i], ph, scanner, o); });
  for (auto& t : pool) t.join();
  EXPECT_EQ(o.resources.object_cache->misses(), 1);
  EXPECT_EQ(o.resources.object_cache->hits(), 2);
  for (int i = 0; i < 3; ++i) EXPECT_TRUE(same_as_uncached(runs[i], plans[i], ph, scanner, o)) << i;
}
