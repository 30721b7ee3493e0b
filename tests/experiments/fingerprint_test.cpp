// The reuse fingerprint covers the engine's options: changing any field the engine's k-space
// depends on changes it (cli/experiments/scan_runner.cpp, hash_engine; a field added to
// EngineOptions fails to compile there until it is hashed or listed as left out).
#include <gtest/gtest.h>

#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "experiments/scan_runner.hpp"
#include "pmc/seqsim/fft_table.hpp"
#include "pmc/seqsim/object_cache.hpp"

namespace {

using namespace pmc;
using namespace pmc::experiments;

TEST(Fingerprint, EveryEngineFieldChangesIt) {
  ScanResult r;
  r.plan = seqsim::plan_fixed(seqsim::preset_protocol("quick"), {}, Eigen::Matrix3d::Identity());
  r.scanner = phantoms::ScannerGeometry::defaults(8);
  ScanSpec base;
  const std::uint64_t h0 = physics_fingerprint(r, base);
  using Edit = std::function<void(seqsim::EngineOptions&)>;
  const std::vector<std::pair<std::string, Edit>> edits = {
      {"effects", [](auto& o) { o.physics.effects.spinhistory = !o.physics.effects.spinhistory; }},
      {"n_coils", [](auto& o) { o.physics.n_coils += 1; }},
      {"snr", [](auto& o) { o.physics.snr *= 2; }},
      {"supersample", [](auto& o) { o.accuracy.supersample += 1; }},
      {"grid_factor", [](auto& o) { o.accuracy.grid_factor += 0.1; }},
      {"max_spacing_mm", [](auto& o) { o.accuracy.max_spacing_mm += 0.1; }},
      {"margin_mm", [](auto& o) { o.accuracy.margin_mm += 1; }},
      {"kernel_width", [](auto& o) { o.accuracy.kernel_width += 1; }},
      {"sigma", [](auto& o) { o.accuracy.sigma += 0.25; }},
      {"fft_table",
       [](auto& o) {
         o.accuracy.fft_table = std::make_shared<seqsim::FftTable>(
             std::vector<seqsim::FftRate>{{16, 1.0}, {18, 1.5}}, "test table");
       }},
      {"readout_segments", [](auto& o) { o.accuracy.readout_segments += 1; }},
      {"node_rotation_deg", [](auto& o) { o.accuracy.node_rotation_deg += 1; }},
      {"node_translation_mm", [](auto& o) { o.accuracy.node_translation_mm += 1; }},
      {"node_tolerance_deg", [](auto& o) { o.accuracy.node_tolerance_deg += 0.1; }},
      {"node_tolerance_mm", [](auto& o) { o.accuracy.node_tolerance_mm += 0.1; }},
      {"node_interpolation",
       [](auto& o) { o.accuracy.node_interpolation = seqsim::NodeInterpolation::time; }},
      {"node_reuse", [](auto& o) { o.accuracy.node_reuse = false; }},
      {"history_tolerance", [](auto& o) { o.accuracy.history_tolerance *= 2; }},
      {"coil_table_mm", [](auto& o) { o.accuracy.coil_table_mm += 1; }},
      {"bake_static_pose",
       [](auto& o) { o.accuracy.bake_static_pose = !o.accuracy.bake_static_pose; }},
      {"separable_lines",
       [](auto& o) { o.accuracy.separable_lines = !o.accuracy.separable_lines; }},
      {"first_pose_frame",
       [](auto& o) { o.accuracy.first_pose_frame = !o.accuracy.first_pose_frame; }},
      {"fine_grid",
       [](auto& o) {
         o.accuracy.fine_grid = phantoms::Grid3::centred({8, 8, 8}, Eigen::Vector3d::Ones());
       }},
  };
  for (const auto& [name, edit] : edits) {
    ScanSpec s = base;
    edit(s.engine);
    EXPECT_NE(physics_fingerprint(r, s), h0) << name << " does not change the fingerprint";
  }
  // Left out on purpose: the noise stage's inputs, the resources (thread count, memory budget:
  // every chunk layout gives the same bits, tests/seqsim/chunks_test.cpp; the cache) and the hooks.
  ScanSpec s = base;
  s.engine.physics.seed += 1;
  s.engine.physics.noise_seed = 7;
  s.engine.resources.grid_memory_gib /= 8;
  s.engine.hooks.defer_noise = !s.engine.hooks.defer_noise;
  s.engine.resources.threads += 1;
  s.engine.resources.object_cache = std::make_shared<seqsim::ObjectCache>();
  s.engine.hooks.progress = [](const std::string&) {};
  EXPECT_EQ(physics_fingerprint(r, s), h0);
}

}  // namespace
