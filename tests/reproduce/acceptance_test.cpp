// The acceptance criteria of docs/reproduce.md at full size, on the files of a finished `pmcsim
// reproduce all` (10 minutes on 2 cores: not run by CI). Point PMC_REPRODUCE_DIR at its output
// directory:
//   PMC_REPRODUCE_DIR=results ctest --test-dir build/release -R FullSize --output-on-failure
// Without it the tests are skipped (and say so). The quick run's numbers are not the paper's, so
// they are not checked here (tests/reproduce/reproduce_test.cpp checks its files).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;

namespace {

using Row = std::map<std::string, std::string>;

std::vector<Row> read_csv(const fs::path& p) {
  std::ifstream f(p);
  EXPECT_TRUE(f.good()) << "cannot read " << p;
  std::string line;
  std::vector<std::string> cols;
  std::vector<Row> rows;
  while (std::getline(f, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> cells;
    std::stringstream ss(line);
    for (std::string c; std::getline(ss, c, ',');) cells.push_back(c);
    if (cols.empty()) {
      cols = cells;
      continue;
    }
    EXPECT_EQ(cells.size(), cols.size()) << p << ": " << line;
    Row r;
    for (std::size_t i = 0; i < cols.size() && i < cells.size(); ++i) r[cols[i]] = cells[i];
    rows.push_back(r);
  }
  return rows;
}

double num(const Row& r, const std::string& key) {
  const auto it = r.find(key);
  EXPECT_NE(it, r.end()) << "no column " << key;
  return it == r.end() ? std::numeric_limits<double>::quiet_NaN() : std::stod(it->second);
}

double axis_gap_deg(const Row& r, const std::string& a, const std::string& b) {
  double dot = 0, na = 0, nb = 0;
  for (const char* c : {"_x", "_y", "_z"}) {
    const double x = num(r, a + "_axis" + c), y = num(r, b + "_axis" + c);
    dot += x * y;
    na += x * x;
    nb += y * y;
  }
  return std::acos(std::clamp(dot / std::sqrt(na * nb), -1.0, 1.0)) * 180.0 / M_PI;
}

fs::path full_dir() {
  const char* d = std::getenv("PMC_REPRODUCE_DIR");
  return d ? fs::path(d) : fs::path();
}

#define NEED_FULL_RUN()                                                              \
  const fs::path dir = full_dir();                                                   \
  if (dir.empty())                                                                   \
    GTEST_SKIP() << "set PMC_REPRODUCE_DIR to the output of `pmcsim reproduce all`"; \
  ASSERT_TRUE(fs::exists(dir / "summary.csv")) << dir << " holds no finished run"

}  // namespace

TEST(FullSize, TableOneSensorAndRegistrationAgreeAndBothMatchTheTruth) {
  NEED_FULL_RUN();
  const auto rows = read_csv(dir / "table1.csv");
  ASSERT_EQ(rows.size(), 5u);
  for (const Row& r : rows) {
    const double reg = num(r, "reg_angle_deg"), sensor = num(r, "sensor_angle_deg"),
                 truth = num(r, "true_angle_deg");
    SCOPED_TRACE("test " + r.at("test"));
    EXPECT_LE(std::abs(sensor - reg), 1.0);  // the paper's largest gap is 0.84°
    EXPECT_LE(axis_gap_deg(r, "sensor", "reg"), 3.0);
    EXPECT_LE(std::abs(sensor - truth), 1.0);
    EXPECT_LE(axis_gap_deg(r, "sensor", "true"), 3.0);
    EXPECT_LE(std::abs(reg - truth), 1.0);
    EXPECT_LE(axis_gap_deg(r, "reg", "true"), 3.0);
  }
}

TEST(FullSize, FigNineCorrectionHelpsAtEveryLevelAndDegradesAtSevere) {
  NEED_FULL_RUN();
  std::map<std::string, Row> by_level;
  for (const Row& r : read_csv(dir / "fig9_metrics.csv")) by_level[r.at("level")] = r;
  ASSERT_EQ(by_level.size(), 4u);
  for (const char* level : {"mild", "moderate", "strong", "severe"}) {
    ASSERT_TRUE(by_level.count(level)) << level;
    const Row& r = by_level[level];
    EXPECT_LT(num(r, "nrmse_corrected"), num(r, "nrmse_uncorrected")) << level;
    EXPECT_GT(num(r, "ssim_corrected"), num(r, "ssim_uncorrected")) << level;
  }
  EXPECT_GE(num(by_level["severe"], "nrmse_corrected"),
            2.0 * num(by_level["mild"], "nrmse_corrected"));
}

TEST(FullSize, AblationHasEveryImperfectionAloneAndAllForEveryTest) {
  NEED_FULL_RUN();
  std::map<std::string, std::set<int>> tests;
  for (const Row& r : read_csv(dir / "ablation.csv"))
    tests[r.at("imperfection")].insert(std::stoi(r.at("test")));
  EXPECT_EQ(tests.size(), 21u);  // 19 imperfections alone, none, all
  for (const auto& [name, t] : tests) EXPECT_EQ(t.size(), 5u) << name;
  ASSERT_TRUE(tests.count("none") && tests.count("all"));
}
