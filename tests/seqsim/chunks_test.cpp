// Chunk layouts (engine.hpp chunk_layout): when one coil's readout segments exceed grid_memory_gib,
// a chunk holds a group of them and the samples between groups are handed on. The k-space must not
// depend on the layout: bit for bit against the whole-coil layout, at several time nodes, for one
// plan and for shared plans.
#include <gtest/gtest.h>

#include "sim_frame.hpp"  // detail::lines_of_all

#include "direct_util.hpp"
#include "pmc/core/error.hpp"
#include "pmc/seqsim/nufft.hpp"

using namespace pmc;
using namespace pmc::seqsim;
using seqsim_test::tiny;

namespace {

// A 0→6° sweep about an oblique axis with a drift, a new pose every line; `corrected`: G = A.
ScanPlan sweep(bool corrected) {
  return seqsim_test::oblique_sweep(6.0, Eigen::Vector3d(2, 1, -3).normalized(),
                                    Eigen::Vector3d(0.2, -0.1, 0.3), corrected);
}

// The general path's chunks (the corrected sweep would take the separable path, which has coil
// groups instead: separable_test.cpp).
EngineOptions options() {
  EngineOptions o = seqsim_test::small_case("coils,b0,t2star", 3);
  o.accuracy.separable_lines = false;
  return o;
}

// The budget that holds `bases` grids of the plan's fine grid (and a little to spare).
double gib_for(int bases, const ScanPlan& plan, const phantoms::Phantom& ph,
               const EngineOptions& o) {
  const auto scanner = phantoms::ScannerGeometry::defaults(8);
  const auto m =
      Nufft3::oversampled_size(common_grid({&plan}, ph, scanner, o).grid.n, o.accuracy.sigma,
                               o.accuracy.kernel_width, o.accuracy.fft_table.get());
  return (bases + 0.5) * 8.0 * m[0] * m[1] * m[2] / double(1ull << 30);
}

}  // namespace

TEST(ChunkLayout, SplitsACoilsSegmentsOnlyWhenOneCoilDoesNotFit) {
  EngineOptions o;
  const std::array<int, 3> n{100, 100, 100};
  const auto m = Nufft3::oversampled_size(n, o.accuracy.sigma, o.accuracy.kernel_width,
                                          o.accuracy.fft_table.get());
  const double basis_gib = 8.0 * m[0] * m[1] * m[2] / double(1ull << 30);
  o.resources.grid_memory_gib = 8.5 * basis_gib;  // two whole coils of 4 segments
  ChunkLayout lay = chunk_layout(n, o, 8, 4);
  EXPECT_EQ(lay.coils_per_chunk, 2);
  EXPECT_EQ(lay.segments_per_chunk, 4);
  EXPECT_EQ(lay.n_chunks(), 4);
  o.resources.grid_memory_gib =
      3.5 * basis_gib;  // 3 grids: 4 segments in two groups of 2 (not 3 + 1)
  lay = chunk_layout(n, o, 8, 4);
  EXPECT_EQ(lay.coils_per_chunk, 1);
  EXPECT_EQ(lay.segments_per_chunk, 2);
  EXPECT_EQ(lay.n_chunks(), 16);
  EXPECT_LE(lay.bases() * basis_gib, o.resources.grid_memory_gib);
  o.resources.grid_memory_gib =
      0.1 * basis_gib;  // less than one grid: one segment a chunk, the floor
  lay = chunk_layout(n, o, 8, 4);
  EXPECT_EQ(lay.segments_per_chunk, 1);
  EXPECT_EQ(lay.n_chunks(), 32);
  o.resources.grid_memory_gib = 0;
  EXPECT_THROW(simulate(sweep(false), phantoms::make_phantom("ellipsoids"),
                        phantoms::ScannerGeometry::defaults(8), o),
               pmc::Error);
}

TEST(ChunkLayout, PartCoilChunksGiveBitIdenticalKSpace) {
  const ScanPlan plan = sweep(true);
  const phantoms::Phantom ph = phantoms::make_phantom("ellipsoids");
  const auto scanner = phantoms::ScannerGeometry::defaults(8);
  const EngineOptions whole = options();
  EngineStats ref_stats;
  const KSpace ref = simulate(plan, ph, scanner, whole, &ref_stats);
  ASSERT_GT(ref_stats.n_nodes, 2);
  ASSERT_EQ(ref_stats.segments, 4);
  ASSERT_EQ(ref_stats.n_chunks, 1);  // all 3 coils × 4 segments in one chunk
  for (int bases : {1, 2, 3}) {      // segment groups 1+1+1+1, 2+2, 2+2 (3 does not split 4 evenly)
    EngineOptions part = whole;
    part.resources.grid_memory_gib = gib_for(bases, plan, ph, whole);
    EngineStats st;
    const KSpace ks = simulate(plan, ph, scanner, part, &st);
    EXPECT_EQ(st.n_chunks, 3 * (bases == 1 ? 4 : 2)) << bases;
    EXPECT_EQ(ks.n_lines_complete, ref.n_lines_complete);
    EXPECT_TRUE(ks.data == ref.data) << "grids per chunk " << bases << ": normwise "
                                     << seqsim_test::rel_error(ks.data, ref.data).norm;
  }
}

TEST(ChunkLayout, SharedPlansWithPartCoilChunksAreBitIdentical) {
  const ScanPlan corrected = sweep(true), uncorrected = sweep(false);
  const phantoms::Phantom ph = phantoms::make_phantom("ellipsoids");
  const auto scanner = phantoms::ScannerGeometry::defaults(8);
  const EngineOptions whole = options();
  const std::vector<KSpace> ref = simulate_shared({&corrected, &uncorrected}, ph, scanner, whole);
  EngineOptions part = whole;
  const ScanPlan both = detail::lines_of_all({&corrected, &uncorrected});
  part.resources.grid_memory_gib = gib_for(1, both, ph, whole);
  EngineStats st;
  const std::vector<KSpace> ks =
      simulate_shared({&corrected, &uncorrected}, ph, scanner, part, &st);
  EXPECT_EQ(st.n_chunks, 12);
  ASSERT_EQ(ks.size(), 2u);
  for (size_t j = 0; j < 2; ++j) EXPECT_TRUE(ks[j].data == ref[j].data) << "plan " << j;
}
