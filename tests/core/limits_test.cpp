// One definition of each limit (pmc/core/limits.hpp), read by every layer that checks it: the
// engine, the scanner model, the protocol, the raster and the cost model accept the limit and
// reject limit + 1 as bad input. (The CLI's own checks: tests/cli/cli_test.cpp, CliLimits.)
#include <gtest/gtest.h>

#include <string>

#include "experiments/engine_cost.hpp"
#include "pmc/core/error.hpp"
#include "pmc/core/limits.hpp"
#include "pmc/phantoms/phantom.hpp"
#include "pmc/phantoms/scanner.hpp"
#include "pmc/seqsim/engine.hpp"
#include "pmc/seqsim/protocol.hpp"
#include "pmc/seqsim/scan_plan.hpp"

namespace {

using pmc::core::kMaxCoils;
using pmc::core::range_text;

// f() throws a bad-input pmc::Error whose message holds `needle`.
template <typename F>
void expect_bad_input(F&& f, const std::string& needle) {
  try {
    f();
    ADD_FAILURE() << "accepted; expected an error naming " << needle;
  } catch (const pmc::Error& e) {
    EXPECT_EQ(e.kind(), pmc::ErrorKind::kBadInput) << e.what();
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

pmc::seqsim::EngineOptions with_coils(int n) {
  pmc::seqsim::EngineOptions o;
  o.physics.effects = pmc::seqsim::Effects::parse("coils");
  o.physics.n_coils = n;
  return o;
}

// The engine's plan of a quick still scan of the sphere (what simulate() and reproduce --dry-run's
// cost model both read).
pmc::seqsim::EnginePlan plan_of(const pmc::seqsim::EngineOptions& o) {
  static const auto protocol = pmc::seqsim::preset_protocol("quick");
  static const auto plan = pmc::seqsim::plan_fixed(protocol, {}, Eigen::Matrix3d::Identity());
  static const auto phantom = pmc::phantoms::make_phantom("sphere");
  static const auto scanner = pmc::phantoms::ScannerGeometry::defaults(kMaxCoils);
  return pmc::seqsim::make_engine_plan({&plan}, phantom, scanner, o);
}

TEST(Limits, CoilCountInEngineScannerAndCostModel) {
  EXPECT_EQ(plan_of(with_coils(kMaxCoils)).channels, kMaxCoils);
  expect_bad_input(
      [] { plan_of(with_coils(kMaxCoils + 1)); },
      "coils=" + std::to_string(kMaxCoils + 1) + " must be in " + range_text(kMaxCoils));
  expect_bad_input([] { plan_of(with_coils(0)); }, "coils=0");

  EXPECT_EQ(pmc::phantoms::ScannerGeometry::defaults(kMaxCoils).coils.size(),
            std::size_t(kMaxCoils));
  expect_bad_input([] { pmc::phantoms::ScannerGeometry::defaults(kMaxCoils + 1); },
                   range_text(kMaxCoils));

  // reproduce --dry-run's cost model counts the plan's channels.
  auto fewer = with_coils(kMaxCoils);
  fewer.physics.n_coils = kMaxCoils / 2;
  EXPECT_GT(pmc::experiments::estimate_cost(plan_of(with_coils(kMaxCoils))).gather_s,
            pmc::experiments::estimate_cost(plan_of(fewer)).gather_s);
}

TEST(Limits, ReadoutSegmentsInEngineAndCostModel) {
  pmc::seqsim::EngineOptions o;
  o.physics.effects = pmc::seqsim::Effects::parse("b0");
  o.accuracy.readout_segments = pmc::core::kMaxReadoutSegments;
  EXPECT_EQ(plan_of(o).segments, pmc::core::kMaxReadoutSegments);
  o.accuracy.readout_segments = pmc::core::kMaxReadoutSegments + 1;
  expect_bad_input([&] { plan_of(o); }, range_text(pmc::core::kMaxReadoutSegments));
}

TEST(Limits, MatrixSizeInProtocols) {
  pmc::seqsim::Protocol p = pmc::seqsim::preset_protocol("quick");
  p.matrix = {pmc::core::kMaxMatrix, 8, 4};
  EXPECT_NO_THROW(p.validate("test"));
  p.matrix[1] = pmc::core::kMaxMatrix + 1;
  expect_bad_input([&] { p.validate("test"); },
                   "matrix[1] (phase)=" + std::to_string(pmc::core::kMaxMatrix + 1) +
                       " must be in " + range_text(pmc::core::kMaxMatrix));
}

TEST(Limits, RasterSupersample) {
  const auto phantom = pmc::phantoms::make_phantom("sphere");
  const auto grid = pmc::phantoms::Grid3::centred({2, 2, 2}, Eigen::Vector3d(40, 40, 40));
  const std::vector<double> values{0.0, 1.0};
  EXPECT_EQ(
      pmc::phantoms::rasterize(phantom, grid, values, pmc::core::kMaxRasterSupersample).size(), 8u);
  expect_bad_input(
      [&] {
        pmc::phantoms::rasterize(phantom, grid, values, pmc::core::kMaxRasterSupersample + 1);
      },
      range_text(pmc::core::kMaxRasterSupersample));
}

}  // namespace
