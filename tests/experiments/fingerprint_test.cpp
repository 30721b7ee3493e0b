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
      {"effects", [](auto& o) { o.effects.spinhistory = !o.effects.spinhistory; }},
      {"n_coils", [](auto& o) { o.n_coils += 1; }},
      {"snr", [](auto& o) { o.snr *= 2; }},
      {"supersample", [](auto& o) { o.supersample += 1; }},
      {"grid_factor", [](auto& o) { o.grid_factor += 0.1; }},
      {"max_spacing_mm", [](auto& o) { o.max_spacing_mm += 0.1; }},
      {"margin_mm", [](auto& o) { o.margin_mm += 1; }},
      {"kernel_width", [](auto& o) { o.kernel_width += 1; }},
      {"sigma", [](auto& o) { o.sigma += 0.25; }},
      {"fft_table",
       [](auto& o) {
         o.fft_table = std::make_shared<seqsim::FftTable>(
             std::vector<seqsim::FftRate>{{16, 1.0}, {18, 1.5}}, "test table");
       }},
      {"readout_segments", [](auto& o) { o.readout_segments += 1; }},
      {"node_rotation_deg", [](auto& o) { o.node_rotation_deg += 1; }},
      {"node_translation_mm", [](auto& o) { o.node_translation_mm += 1; }},
      {"node_tolerance_deg", [](auto& o) { o.node_tolerance_deg += 0.1; }},
      {"node_tolerance_mm", [](auto& o) { o.node_tolerance_mm += 0.1; }},
      {"node_interpolation",
       [](auto& o) { o.node_interpolation = seqsim::NodeInterpolation::time; }},
      {"history_tolerance", [](auto& o) { o.history_tolerance *= 2; }},
      {"coil_table_mm", [](auto& o) { o.coil_table_mm += 1; }},
      {"grid_memory_gib", [](auto& o) { o.grid_memory_gib += 1; }},
      {"bake_static_pose", [](auto& o) { o.bake_static_pose = !o.bake_static_pose; }},
      {"separable_lines", [](auto& o) { o.separable_lines = !o.separable_lines; }},
      {"fine_grid",
       [](auto& o) {
         o.fine_grid = phantoms::Grid3::centred({8, 8, 8}, Eigen::Vector3d::Ones());
       }},
  };
  for (const auto& [name, edit] : edits) {
    ScanSpec s = base;
    edit(s.engine);
    EXPECT_NE(physics_fingerprint(r, s), h0) << name << " does not change the fingerprint";
  }
  // Left out on purpose: the noise stage's inputs, the thread count, the cache and the hooks.
  ScanSpec s = base;
  s.engine.noise_seed = 7;
  s.engine.defer_noise = !s.engine.defer_noise;
  s.engine.threads += 1;
  s.engine.object_cache = std::make_shared<seqsim::ObjectCache>();
  s.engine.progress = [](const std::string&) {};
  EXPECT_EQ(physics_fingerprint(r, s), h0);
}

}  // namespace
