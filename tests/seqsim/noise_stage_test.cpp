// The noise stage (docs/engine.md, "Noise stage"): noiseless k-space plus a draw per noise seed.
#include <gtest/gtest.h>

#include "pmc/phantoms/phantom.hpp"
#include "pmc/seqsim/engine.hpp"
#include "test_util.hpp"

using namespace pmc;
using namespace pmc::seqsim;

namespace {

struct NoiseCase {
  Protocol p = preset_protocol("quick");
  ScanPlan plan = plan_fixed(p, {}, Eigen::Matrix3d::Identity());
  phantoms::Phantom ph = phantoms::make_phantom("pineapple");
  phantoms::ScannerGeometry scanner = phantoms::ScannerGeometry::defaults(2);
  EngineOptions o;
  NoiseCase() {
    o.physics.effects = Effects::parse("coils,noise");
    o.physics.n_coils = 2;
  }
};

}  // namespace

// The engine's own draw equals the noiseless k-space plus add_receiver_noise of the same seed; an
// explicit noise_seed equal to seed changes nothing (so `pmcsim scan` without --noise-seed writes
// what it wrote before); another noise seed changes only the noise.
TEST(NoiseStage, DeferredNoiseEqualsTheEnginesOwnDraw) {
  NoiseCase s;
  s.o.physics.seed = 7;
  const KSpace direct = simulate(s.plan, s.ph, s.scanner, s.o);
  EngineOptions same = s.o;
  same.physics.noise_seed = 7;
  EXPECT_EQ(simulate(s.plan, s.ph, s.scanner, same).data, direct.data);
  EngineOptions deferred = s.o;
  deferred.hooks.defer_noise = true;
  KSpace clean = simulate(s.plan, s.ph, s.scanner, deferred);
  EXPECT_EQ(clean.noise_sd, direct.noise_sd);
  EXPECT_GT(clean.noise_sd, 0);
  KSpace again = clean;
  add_receiver_noise(again, 7);
  EXPECT_EQ(again.data, direct.data);
  EngineOptions other = s.o;
  other.physics.noise_seed = 8;
  const KSpace o8 = simulate(s.plan, s.ph, s.scanner, other);
  EXPECT_NE(o8.data, direct.data);
  KSpace c8 = clean;
  add_receiver_noise(c8, 8);
  EXPECT_EQ(c8.data, o8.data);
  // No noise effect: nothing to add.
  KSpace none = clean;
  none.noise_sd = 0;
  add_receiver_noise(none, 8);
  EXPECT_EQ(none.data, clean.data);
}

TEST(NoiseStage, RoleSeedsAreStableAndDistinct) {
  EXPECT_EQ(noise_seed_for(1, "fig9/mild/stationary"), noise_seed_for(1, "fig9/mild/stationary"));
  EXPECT_NE(noise_seed_for(1, "fig9/mild/stationary"), noise_seed_for(1, "fig9/mild/corrected"));
  EXPECT_NE(noise_seed_for(1, "fig9/mild/stationary"), noise_seed_for(2, "fig9/mild/stationary"));
  EXPECT_NE(noise_seed_for(1, "fig9/mild/stationary"), noise_seed_for(1, "fig9/mild/stationary#1"));
}
