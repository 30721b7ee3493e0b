// The oversampled FFT lengths (pmc/seqsim/fft_table.hpp): the rule, the run-time table, its file.
#include <gtest/gtest.h>

#include <unistd.h>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "direct_util.hpp"
#include "pmc/core/error.hpp"
#include "pmc/seqsim/engine.hpp"
#include "pmc/seqsim/fft_table.hpp"
#include "pmc/seqsim/nufft.hpp"

using pmc::seqsim::fft_length;
using pmc::seqsim::FftRate;
using pmc::seqsim::FftTable;
using pmc::seqsim::next_235_even;
using pmc::seqsim::Nufft3;

namespace {

// The largest prime factor of n ≥ 2, by trial division over every integer.
int largest_prime_factor(int n) {
  int largest = 1;
  for (int d = 2; d * d <= n; ++d)
    while (n % d == 0) {
      largest = d;
      n /= d;
    }
  return std::max(largest, n);
}

bool smooth(int n) { return n == 1 || largest_prime_factor(n) <= 5; }

// The rule, spelled out independently: scan every integer from the target up.
int brute_rule(int target) {
  for (int m = std::max(target, 2);; ++m)
    if (m % 2 == 0 && smooth(m)) return m;
}

// The table's choice, spelled out independently: every integer in [target, 1.2·target].
int brute_table(int target, const std::vector<FftRate>& rates) {
  auto rate = [&](int m) {
    for (const auto& r : rates)
      if (r.length == m) return r.ns_per_point;
    return -1.0;
  };
  int first = target;
  while (!smooth(first)) ++first;
  if (rate(first) < 0) return brute_rule(target);
  int best = first;
  for (int m = first + 1; m <= target + target / 5; ++m)
    if (smooth(m) && rate(m) > 0 && m * rate(m) < best * rate(best)) best = m;
  return best * rate(best) <= 0.75 * first * rate(first) ? best : first;
}

std::string file_with(const std::string& name, const std::string& text) {
  const std::string path = seqsim_test::scratch(std::to_string(::getpid()) + "-" + name);
  std::ofstream(path) << text;
  return path;
}

// read() of `text` throws bad_input whose one-line message holds each needle.
void expect_bad(const std::string& name, const std::string& text,
                const std::vector<std::string>& needles) {
  const std::string path = file_with(name, text);
  try {
    FftTable::read(path);
    ADD_FAILURE() << name << ": accepted";
  } catch (const pmc::Error& e) {
    const std::string what = e.what();
    EXPECT_EQ(e.kind(), pmc::ErrorKind::kBadInput) << what;
    EXPECT_EQ(what.find('\n'), std::string::npos) << what;
    EXPECT_NE(what.find(path), std::string::npos) << what;
    for (const auto& n : needles) EXPECT_NE(what.find(n), std::string::npos) << n << " / " << what;
  }
}

}  // namespace

TEST(FftLengths, RuleIsTheNextEven235SmoothLength) {
  for (int n = -3; n <= 6000; ++n) ASSERT_EQ(next_235_even(n), brute_rule(n)) << n;
  EXPECT_EQ(next_235_even(1), 2);
  EXPECT_EQ(next_235_even(7), 8);
  EXPECT_EQ(next_235_even(15), 16);  // 15 is smooth but odd
  EXPECT_EQ(next_235_even(650), 720);
  EXPECT_EQ(next_235_even(1000001), 1012500);
  for (int n = 1; n <= 3000; ++n) EXPECT_EQ(fft_length(n, nullptr), brute_rule(n)) << n;
}

// σ = 2, W = 7: per axis the rule applied to max(2n, 14). The fig9 fine grids (stationary,
// fig9-moderate, fig9-severe), their lengths by hand: 608 → 640 (608 = 2⁵·19, 610..638 each have a
// factor above 5), 650 → 720, 714 → 720; 378 → 384, 394 → 400, 416 → 432; 118 → 120, 128 → 128,
// 172 → 180.
TEST(FftLengths, OversampledSizesFollowTheRule) {
  for (int n = 1; n <= 1100; ++n) {
    const auto m = Nufft3::oversampled_size({n, n + 1, 3}, 2.0, 7, nullptr);
    ASSERT_EQ(m[0], brute_rule(std::max(2 * n, 14))) << n;
    ASSERT_EQ(m[1], brute_rule(std::max(2 * n + 2, 14))) << n;
    ASSERT_EQ(m[2], 16);  // 2W = 14 = 2·7
  }
  EXPECT_EQ(Nufft3::oversampled_size({304, 189, 59}, 2.0, 7, nullptr),
            (std::array<int, 3>{640, 384, 120}));
  EXPECT_EQ(Nufft3::oversampled_size({325, 197, 64}, 2.0, 7, nullptr),
            (std::array<int, 3>{720, 400, 128}));
  EXPECT_EQ(Nufft3::oversampled_size({357, 208, 86}, 2.0, 7, nullptr),
            (std::array<int, 3>{720, 432, 180}));
  // σ·n is rounded up before the rule: 1.75 · 101 = 176.75 → 177 → 180.
  EXPECT_EQ(Nufft3::oversampled_size({101, 8, 7}, 1.75, 7, nullptr)[0], 180);
  Nufft3 sizes({325, 197, 64}, 1, 7, 2.0, 1, false);
  EXPECT_EQ(sizes.oversampled(), (std::array<int, 3>{720, 400, 128}));
}

TEST(FftLengths, TableTakesTheCheapestLengthWhenItSavesAQuarter) {
  // 675 (the smallest smooth length ≥ 650) costs 675 × 4 = 2700; 720 × 1.5 = 1080, 768 × 1 = 768:
  // 768 is at most 3/4 of 2700.
  const FftTable t({{675, 4.0}, {720, 1.5}, {750, 3.0}, {768, 1.0}, {800, 0.5}});
  EXPECT_EQ(t.length(650), 768);  // 800 is beyond 650 + 130
  EXPECT_EQ(t.length(667), 800);  // 667 + 133 = 800: in range
  // A saving under a quarter keeps the smallest length, odd or not.
  const FftTable near({{675, 1.0}, {720, 0.9}});
  EXPECT_EQ(near.length(650), 675);
  // Lengths the table does not list are no candidates; where it lacks the smallest smooth length
  // it says nothing: the rule.
  const FftTable sparse({{640, 1.0}, {720, 0.1}});
  EXPECT_EQ(sparse.length(640), 720);  // 640: 640; 720: 72
  EXPECT_EQ(sparse.length(608), 640);  // 625 unlisted: the rule's 640
  EXPECT_EQ(sparse.length(650), 720);  // 675 unlisted: the rule's 720
  EXPECT_EQ(sparse.length(10), 10);    // the rule
  EXPECT_EQ(fft_length(650, &t), 768);
  EXPECT_EQ(Nufft3::oversampled_size({325, 197, 64}, 2.0, 7, &t)[0], 768);
  Nufft3 sized({325, 8, 8}, 1, 7, 2.0, 1, false, &t);
  EXPECT_EQ(sized.oversampled()[0], 768);
  EXPECT_EQ(sized.oversampled()[1], 16);  // unlisted: the rule
}

TEST(FftLengths, TableMatchesAnIndependentSelectionOnRandomTables) {
  std::mt19937 rng(17);
  std::uniform_real_distribution<double> rate(0.3, 5.0);
  std::bernoulli_distribution listed(0.85);
  for (int trial = 0; trial < 20; ++trial) {
    std::vector<FftRate> rates;
    for (int n = 1; n <= 1500; ++n)
      if (smooth(n) && listed(rng)) rates.push_back({n, rate(rng)});
    const FftTable t(rates);
    for (int target = 1; target <= 1200; ++target)
      ASSERT_EQ(t.length(target), brute_table(target, rates)) << trial << " " << target;
  }
}

TEST(FftLengths, TableFileRoundTrips) {
  const FftTable t({{16, 0.73}, {18, 1.51}, {20, 0.8375}, {1080, 1.2}}, "made");
  const std::string path = seqsim_test::scratch(std::to_string(::getpid()) + "-table.csv");
  t.write(path, {"a comment", "another"});
  std::ifstream in(path);
  std::string first;
  std::getline(in, first);
  EXPECT_EQ(first, "# a comment");
  const FftTable back = FftTable::read(path);
  ASSERT_EQ(back.rates().size(), 4u);
  for (size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(back.rates()[i].length, t.rates()[i].length);
    EXPECT_NEAR(back.rates()[i].ns_per_point, t.rates()[i].ns_per_point, 1e-4);
  }
  EXPECT_EQ(back.source(), "fft table " + path);
  // Comments, blank lines, spaces and CRLF are accepted.
  const FftTable loose = FftTable::read(file_with(
      "loose.csv", "# measured\r\n\r\n length , ns_per_point \r\n 16 , 0.5\r\n\n20,1e0\n"));
  ASSERT_EQ(loose.rates().size(), 2u);
  EXPECT_EQ(loose.rates()[1].length, 20);
  EXPECT_EQ(loose.rates()[1].ns_per_point, 1.0);
}

TEST(FftLengths, BadTableFilesNameTheFileLineValueAndExpectation) {
  try {
    FftTable::read("/nonexistent-dir/table.csv");
    ADD_FAILURE() << "accepted";
  } catch (const pmc::Error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent-dir/table.csv: cannot open"),
              std::string::npos)
        << e.what();
  }
  const std::string h = "length,ns_per_point\n";
  expect_bad("empty.csv", "", {"no data rows"});
  expect_bad("header-only.csv", "# x\n" + h, {"no data rows"});
  expect_bad("header.csv", "n,ns\n16,1\n", {":1:", "header 'n,ns'", "length,ns_per_point"});
  expect_bad("columns.csv", h + "16,1,2\n", {":2:", "expected 2 columns", "got 3"});
  expect_bad("one-column.csv", h + "16\n", {":2:", "expected 2 columns", "got 1"});
  expect_bad("trailing-comma.csv", h + "16,\n", {":2:", "ns_per_point value ''"});
  expect_bad("text-length.csv", h + "16,1\nsixteen,1\n", {":3:", "length value 'sixteen'"});
  expect_bad("fraction-length.csv", h + "16.5,1\n", {":2:", "length value '16.5'", "integer"});
  expect_bad("zero-length.csv", h + "0,1\n", {":2:", "length value '0'", "1..1048576"});
  expect_bad("huge-length.csv", h + "99999999999,1\n", {":2:", "'99999999999'", "1..1048576"});
  expect_bad("prime-length.csv", h + "16,1\n# ok\n21,1\n", {":4:", "length=21", "2,3,5-smooth"});
  expect_bad("order.csv", h + "20,1\n18,1\n", {":3:", "length=18", "greater than", "20"});
  expect_bad("repeat.csv", h + "20,1\n20,1\n", {":3:", "length=20", "greater than"});
  expect_bad("zero-rate.csv", h + "16,0\n", {":2:", "ns_per_point value '0'", "> 0"});
  expect_bad("negative-rate.csv", h + "16,-1.5\n", {":2:", "'-1.5'", "> 0"});
  expect_bad("nan-rate.csv", h + "16,nan\n", {":2:", "'nan'", "finite"});
  expect_bad("inf-rate.csv", h + "16,inf\n", {":2:", "'inf'", "finite"});
  expect_bad("text-rate.csv", h + "16,fast\n", {":2:", "'fast'", "number"});
  // The constructor checks the same.
  EXPECT_THROW(FftTable({}), pmc::Error);
  EXPECT_THROW(FftTable({{14, 1.0}}), pmc::Error);
  EXPECT_THROW(FftTable({{16, 1.0}, {16, 1.0}}), pmc::Error);
  EXPECT_THROW(FftTable({{16, std::numeric_limits<double>::quiet_NaN()}}), pmc::Error);
}

// The engine simulates on the lengths its table chooses, with the same physics: a sweep on the
// general path (its own oversampled grid) with lengths from a table that makes every axis longer
// agrees with the rule's k-space to the NUFFT's accuracy.
TEST(FftLengths, EngineUsesTheTablesLengths) {
  using namespace seqsim_test;
  const ScanPlan plan = oblique_sweep(4, Eigen::Vector3d(0.3, 1, 0.2).normalized(),
                                      Eigen::Vector3d(0.2, -0.1, 0.3), false);
  const auto ph = pmc::phantoms::make_phantom("pineapple");
  const auto scanner = pmc::phantoms::ScannerGeometry::defaults(8);
  EngineOptions o = small_case("coils", 2);
  o.accuracy.separable_lines = false;
  EngineStats rule_stats, table_stats;
  const KSpace rule = simulate(plan, ph, scanner, o, &rule_stats);
  std::array<int, 3> expected{};
  for (size_t a = 0; a < 3; ++a) expected[a] = brute_rule(std::max(2 * rule_stats.fine_n[a], 14));
  EXPECT_EQ(rule_stats.oversampled_n, expected);
  // Every listed length but the largest costs 10 a point, the largest 0.1: each axis takes the
  // largest smooth length within 1.2 × its target.
  std::vector<FftRate> rates;
  for (int n = 1; n <= 2000; ++n)
    if (smooth(n)) rates.push_back({n, 10.0});
  std::array<int, 3> longer{};
  for (size_t a = 0; a < 3; ++a) {
    const int target = std::max(2 * rule_stats.fine_n[a], 14);
    longer[a] = target + target / 5;
    while (!smooth(longer[a])) --longer[a];
    for (auto& r : rates)
      if (r.length == longer[a]) r.ns_per_point = 0.1;
  }
  ASSERT_NE(longer, expected);
  o.accuracy.fft_table = std::make_shared<const FftTable>(rates);
  const KSpace table = simulate(plan, ph, scanner, o, &table_stats);
  EXPECT_EQ(table_stats.oversampled_n, longer);
  const Err e = rel_error(table.data, rule.data);
  EXPECT_GT(e.norm, 0);  // another grid: not the same rounding
  std::printf("sweep, oversampled %dx%dx%d (rule) vs %dx%dx%d (table): normwise %.2e, max %.2e\n",
              expected[0], expected[1], expected[2], longer[0], longer[1], longer[2], e.norm,
              e.max);
  EXPECT_LT(e.norm, 1e-5) << e.max;
}
