// `pmcsim reproduce --quick` writes every file of the contract; each parses; its numbers are finite
// and within bounds measured on it (each bound says where it comes from); the report embeds every
// figure and shows the measured numbers beside the paper's.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "pmc/recon/nifti.hpp"
#include "reproduce_files.hpp"

namespace fs = std::filesystem;
namespace rf = pmc::test::reproduce;

namespace {

std::string slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

std::vector<std::string> csv_header(const fs::path& p) {
  std::ifstream f(p);
  std::string line;
  while (std::getline(f, line) && line.rfind('#', 0) == 0) {
  }
  std::vector<std::string> cols;
  std::stringstream ss(line);
  for (std::string c; std::getline(ss, c, ',');) cols.push_back(c);
  return cols;
}

int csv_rows(const fs::path& p) {
  std::ifstream f(p);
  std::string line;
  int n = -1;
  while (std::getline(f, line))
    if (!line.empty() && line[0] != '#') ++n;
  return n;
}

// summary.csv: key,value,provenance,source rows; column `field` of each (1: the value).
std::map<std::string, std::string> read_summary(const fs::path& dir, std::size_t field = 1) {
  std::ifstream f(dir / "summary.csv");
  std::map<std::string, std::string> out;
  std::string line;
  std::getline(f, line);
  EXPECT_EQ(line, "key,value,provenance,source");
  while (std::getline(f, line)) {
    const auto fields = pmc::test::reproduce::split_csv_line(line);
    EXPECT_EQ(fields.size(), 4u) << line;
    if (fields.size() > field) out[fields[0]] = fields[field];
  }
  return out;
}

// A number and nothing else (a measured value, not "not measured: ...").
double number(const std::map<std::string, std::string>& s, const std::string& key) {
  const auto it = s.find(key);
  if (it == s.end()) {
    ADD_FAILURE() << key << " missing";
    return std::nan("");
  }
  char* end = nullptr;
  const double v = std::strtod(it->second.c_str(), &end);
  EXPECT_TRUE(end != it->second.c_str() && *end == '\0') << key << " = " << it->second;
  EXPECT_TRUE(std::isfinite(v)) << key << " = " << it->second;
  return v;
}

const char* const kLoopKeys[] = {"loop_packets_per_s",       "loop_query_p50_us",
                                 "loop_query_p99_us",        "loop_query_p999_us",
                                 "loop_realtime_trs",        "loop_realtime_misses",
                                 "loop_realtime_age_p50_ms", "loop_realtime_age_max_ms"};

// The loop measured with real processes: the device's rate within 1 %, ordered finite percentiles,
// 1024 TRs with plausible misses and ages; the model's values say they are the model's.
// Every column of every CSV file has a provenance in provenance.csv, every summary key one in
// summary.csv; the fitted compliance is listed as fitted; the report marks provenance and shows
// the model parameters.
void check_ProvenanceCoversEveryNumber(const fs::path& dir) {
  std::map<std::string, std::string> prov;  // "file/column" -> provenance
  {
    std::ifstream f(dir / "provenance.csv");
    std::string line;
    std::getline(f, line);
    EXPECT_EQ(line, "file,column,provenance,source");
    while (std::getline(f, line)) {
      const auto fields = pmc::test::reproduce::split_csv_line(line);
      ASSERT_EQ(fields.size(), 4u) << line;
      EXPECT_FALSE(fields[3].empty()) << line;
      prov[fields[0] + "/" + fields[1]] = fields[2];
    }
  }
  int columns = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (e.path().extension() != ".csv" || name == "provenance.csv") continue;
    std::ifstream f(e.path());
    std::string header;
    while (std::getline(f, header) && !header.empty() && header[0] == '#') {
    }
    for (const auto& column : pmc::test::reproduce::split_csv_line(header)) {
      const auto it = prov.find(name + "/" + column);
      ASSERT_NE(it, prov.end()) << name << " column " << column << " has no provenance";
      EXPECT_TRUE(it->second == "measured" || it->second == "model" || it->second == "paper")
          << name << "/" << column << ": " << it->second;
      ++columns;
    }
  }
  EXPECT_GE(columns, 60);
  for (const auto& [key, p] : read_summary(dir, 2))
    EXPECT_TRUE(p == "measured" || p == "model" || p == "paper") << key << ": " << p;
  const auto model_prov = read_summary(dir, 2);
  for (const char* k : {"query_reply_ms", "packet_rate_hz", "missed_updates", "latency_bound_ms"})
    EXPECT_EQ(model_prov.at(k), "model") << k;
  const std::string params = slurp(dir / "model_parameters.csv");
  EXPECT_NE(params.find("mount compliance fraction,0.015,,model,\"fitted to Table I"),
            std::string::npos)
      << params;
  EXPECT_GE(csv_rows(dir / "model_parameters.csv"), 15);
  const std::string report = slurp(dir / "report.html");
  EXPECT_NE(report.find("<h2>Model parameters</h2>"), std::string::npos);
  EXPECT_NE(report.find("data-provenance=\"measured\""), std::string::npos);
  EXPECT_NE(report.find("data-provenance=\"paper\""), std::string::npos);
}

// A quarter of the quick loop's 1024 TRs (see check_LoopBlockIsMeasured).
constexpr double kRealtimeMissBound = 1024 * 0.25;

void check_LoopBlockIsMeasured(const fs::path& dir) {
  const auto s = read_summary(dir);
  EXPECT_NEAR(number(s, "loop_packets_per_s"), 300.0, 3.0);
  const double p50 = number(s, "loop_query_p50_us"), p99 = number(s, "loop_query_p99_us"),
               p999 = number(s, "loop_query_p999_us");
  EXPECT_GT(p50, 0);
  EXPECT_LE(p50, p99);
  EXPECT_LE(p99, p999);
  EXPECT_LT(p50, 5000);  // loopback: far below a TR
  EXPECT_EQ(number(s, "loop_realtime_trs"), 1024);
  const double misses = number(s, "loop_realtime_misses");
  EXPECT_GE(misses, 0);
  // Real-time misses: 0–1 of 1024 on an idle host, 54–203 with other builds running on the same
  // 2 cores. The bound catches a broken loop (which misses every update), not a loaded host.
  EXPECT_LT(misses, kRealtimeMissBound);
  const double age50 = number(s, "loop_realtime_age_p50_ms"),
               age_max = number(s, "loop_realtime_age_max_ms");
  EXPECT_GT(age50, 0);
  EXPECT_LE(age50, age_max);
  EXPECT_LT(age50, 7.5 + 1e3 / 300.0 + 1.0);  // a TR + a packet period + slack
  EXPECT_NE(s.at("query_reply_ms").find("(model:"), std::string::npos) << s.at("query_reply_ms");
  EXPECT_NE(s.at("packet_rate_hz").find("(model:"), std::string::npos) << s.at("packet_rate_hz");
  const std::string html = slurp(dir / "report.html");
  EXPECT_NE(html.find("The loop measured"), std::string::npos);
  for (const char* k : kLoopKeys)
    EXPECT_NE(html.find(std::string("data-key=\"") + k + "\">" + s.at(k) + "<"), std::string::npos)
        << k;
}

// ctest runs every test in its own process, so the run and all the checks live in one test.
fs::path run_reproduce_quick() {
  const fs::path dir = fs::path(PMC_BINARY_DIR) / "reproduce-quick";
  fs::remove_all(dir);
  const std::string cmd = std::string(PMCSIM_EXE) + " reproduce all --quick --out " + dir.string() +
                          " > " + (dir.string() + ".log") + " 2>&1";
  const int rc = std::system(cmd.c_str());
  EXPECT_EQ(WEXITSTATUS(rc), 0) << slurp(dir.string() + ".log");
  return dir;
}

void check_Table1HasTheContractColumnsAndFiveTests(const fs::path& dir_) {
  const std::vector<std::string> want = {"test",           "reg_angle_deg", "reg_axis_x",
                                         "reg_axis_y",     "reg_axis_z",    "sensor_angle_deg",
                                         "sensor_axis_x",  "sensor_axis_y", "sensor_axis_z",
                                         "true_angle_deg", "true_axis_x",   "true_axis_y",
                                         "true_axis_z"};
  EXPECT_EQ(csv_header(dir_ / "table1.csv"), want);
  EXPECT_EQ(csv_rows(dir_ / "table1.csv"), 5);
  EXPECT_NE(slurp(dir_ / "table1.md").find("| test |"), std::string::npos);
}

// frame_pairs.csv is in the PAIRS format and `pmcsim calibrate-frame` fits it; the pairs are
// Table I's rotations (their angles are table1.csv's); frame_calibration.csv judges every test by
// the other four, and X leaves each test's angle gap as it was.
void check_FrameCalibrationFiles(const fs::path& dir) {
  EXPECT_EQ(csv_header(dir / "frame_pairs.csv"),
            (std::vector<std::string>{"sensor_qw", "sensor_qx", "sensor_qy", "sensor_qz", "reg_qw",
                                      "reg_qx", "reg_qy", "reg_qz"}));
  const auto pairs = rf::read_rows(dir / "frame_pairs.csv");
  const auto t1 = rf::read_rows(dir / "table1.csv");
  ASSERT_EQ(pairs.size(), 5u);
  ASSERT_EQ(t1.size(), 5u);
  for (std::size_t i = 0; i < 5; ++i) {
    const double sensor = 2 * std::acos(std::min(1.0, std::abs(rf::cell(pairs[i], "sensor_qw"))));
    const double reg = 2 * std::acos(std::min(1.0, std::abs(rf::cell(pairs[i], "reg_qw"))));
    EXPECT_NEAR(sensor * 180 / M_PI, rf::cell(t1[i], "sensor_angle_deg"), 2e-3) << i;
    EXPECT_NEAR(reg * 180 / M_PI, rf::cell(t1[i], "reg_angle_deg"), 2e-3) << i;
  }
  const auto loo = rf::read_rows(dir / "frame_calibration.csv");
  ASSERT_EQ(loo.size(), 5u);
  for (std::size_t i = 0; i < 5; ++i) {
    EXPECT_NEAR(rf::cell(loo[i], "angle_gap_deg"),
                rf::cell(t1[i], "sensor_angle_deg") - rf::cell(t1[i], "reg_angle_deg"), 6e-3)
        << i;
    // |log(A·(X·B·Xᵀ)ᵀ)| is at least the angle gap: conjugation keeps B's angle.
    EXPECT_GE(rf::cell(loo[i], "residual_after_deg") + 1e-4,
              std::abs(rf::cell(loo[i], "angle_gap_deg")))
        << i;
  }
  const std::string out = (dir / "calibrate-frame.txt").string();
  const int rc = std::system((std::string(PMCSIM_EXE) + " calibrate-frame " +
                              (dir / "frame_pairs.csv").string() + " -o " +
                              (dir / "frame_refit.txt").string() + " > " + out + " 2>&1")
                                 .c_str());
  EXPECT_EQ(WEXITSTATUS(rc), 0) << slurp(out);
  EXPECT_NE(slurp(out).find("pairs=5 "), std::string::npos) << slurp(out);
  EXPECT_NE(slurp(dir / "report.html").find("Frame calibration"), std::string::npos);
}

void check_Fig9MetricsAndAblation(const fs::path& dir_) {
  const auto h = csv_header(dir_ / "fig9_metrics.csv");
  ASSERT_GE(h.size(), 5u);
  EXPECT_EQ(std::vector<std::string>(h.begin(), h.begin() + 5),
            (std::vector<std::string>{"level", "nrmse_corrected", "nrmse_uncorrected",
                                      "ssim_corrected", "ssim_uncorrected"}));
  EXPECT_EQ(csv_rows(dir_ / "fig9_metrics.csv"), 4);
  const std::vector<std::string> floor = {"nrmse_noise_floor", "nrmse_noise_floor_sd",
                                          "ssim_noise_floor", "ssim_noise_floor_sd"};
  ASSERT_GE(h.size(), 16u);
  EXPECT_EQ(std::vector<std::string>(h.end() - 4, h.end()), floor);
  const auto h8 = csv_header(dir_ / "fig8_metrics.csv");
  ASSERT_GE(h8.size(), 9u);
  EXPECT_EQ(std::vector<std::string>(h8.begin(), h8.begin() + 5),
            (std::vector<std::string>{"test", "nrmse_corrected", "ssim_corrected", "nrmse_final",
                                      "ssim_final"}));
  EXPECT_EQ(std::vector<std::string>(h8.end() - 4, h8.end()), floor);
  EXPECT_EQ(csv_rows(dir_ / "fig8_metrics.csv"), 5);
  EXPECT_GT(csv_rows(dir_ / "ablation.csv"), 5 * 10);
  EXPECT_EQ(
      csv_header(dir_ / "compliance_sweep.csv"),
      (std::vector<std::string>{"scale", "compliance_fraction", "test", "sensor_angle_deg",
                                "true_angle_deg", "angle_err_deg", "axis_err_deg", "err_rms_deg"}));
  EXPECT_EQ(csv_rows(dir_ / "compliance_sweep.csv"), 4 * 5);
  // spin_history.csv: two cases, on and off. Through the slab, the history's transients are what
  // the stationary scan lacks: on, the corrected scan differs more at the slab edges.
  EXPECT_EQ(csv_header(dir_ / "spin_history.csv"),
            (std::vector<std::string>{"case", "spin_history", "nrmse_object", "nrmse_edge_bands",
                                      "edge_band_voxels", "slab_mm", "slab_displacement_mm",
                                      "history_nodes", "history_max_deviation"}));
  const auto sh = rf::read_rows(dir_ / "spin_history.csv");
  ASSERT_EQ(sh.size(), 4u);
  std::map<std::string, double> edge, nodes;
  for (const auto& r : sh) {
    const std::string key = r.at("case") + "/" + r.at("spin_history");
    edge[key] = pmc::test::reproduce::cell(r, "nrmse_edge_bands");
    nodes[key] = pmc::test::reproduce::cell(r, "history_nodes");
    EXPECT_GT(pmc::test::reproduce::cell(r, "edge_band_voxels"), 0) << key;
  }
  EXPECT_GT(edge["through-slab/on"], edge["through-slab/off"]);
  EXPECT_GT(nodes["through-slab/on"], 0);
  EXPECT_EQ(nodes["through-slab/off"], 0);
}

void check_EveryImageAndScanLogParses(const fs::path& dir_) {
  for (int k = 0; k < 5; ++k)
    for (const char* which : {"initial", "corrected", "final"}) {
      const auto stem = dir_ / "fig8" / ("test" + std::to_string(k) + "_" + which);
      const auto img = pmc::recon::read_nifti(stem.string() + ".nii.gz");
      EXPECT_GT(img.size(), 1000u);
      EXPECT_EQ(csv_header(stem.string() + ".scanlog.csv").front(), "tr");
      EXPECT_NE(slurp(stem.string() + ".scanlog.csv").find("# trs="), std::string::npos);
    }
  for (const char* level : {"mild", "moderate", "strong", "severe"})
    for (const char* which : {"stationary", "corrected", "uncorrected"})
      EXPECT_GT(pmc::recon::read_nifti(
                    (dir_ / "fig9" / (std::string(level) + "_" + which + ".nii.gz")).string())
                    .size(),
                1000u);
}

void check_ReportEmbedsEveryFigureAndThePapersNumbers(const fs::path& dir_) {
  const std::string html = slurp(dir_ / "report.html");
  int figures = 0;
  for (const auto& e : fs::directory_iterator(dir_ / "figures")) {
    if (e.path().extension() != ".png") continue;
    ++figures;
    EXPECT_EQ(slurp(e.path()).substr(1, 3), "PNG");
    EXPECT_NE(html.find("data-file=\"" + e.path().filename().string() + "\""), std::string::npos)
        << e.path().filename();
  }
  EXPECT_GE(figures, 5 * 2 + 4 * 2 + 1);
  EXPECT_EQ(html.find("src=\"figures/"), std::string::npos);  // self-contained
  EXPECT_NE(html.find("0.84"), std::string::npos);            // the paper's largest Table I gap
  EXPECT_NE(html.find("12.7"), std::string::npos);            // the paper's latency bound
  EXPECT_NE(html.find("max_sensor_reg_angle_gap_deg"), std::string::npos);
  EXPECT_NE(html.find("noise floor NRMSE"), std::string::npos);
  // The fitted parameter is shown as fitted, and the claims as the run's files state them.
  EXPECT_NE(html.find("Compliance sweep"), std::string::npos);
  EXPECT_NE(html.find("fitted to Table I"), std::string::npos);
  EXPECT_NE(html.find("Fitted again on this run's sweep"), std::string::npos);
  EXPECT_NE(html.find("Claims as they hold in this run"), std::string::npos);
}

// scans.csv: one row per scan; only scans with identical plans reuse a simulation, and a reused
// scan differs from its source by its own noise draw.
void check_ScansCsvReusesOnlyIdenticalScans(const fs::path& dir) {
  std::ifstream f(dir / "scans.csv");
  std::string line;
  std::getline(f, line);
  EXPECT_EQ(line.rfind("scan,lines,nodes,fine_grid,", 0), 0u) << line;
  // The spin history's own nodes, counted when the engine ran.
  EXPECT_NE(line.find(",history_nodes"), std::string::npos) << line;
  int rows = 0;
  std::map<std::string, std::string> reuse, grid, history_nodes;
  for (const rf::Row& r : rf::read_rows(dir / "scans.csv")) {
    ++rows;
    if (!r.at("reuse_of").empty()) reuse[r.at("scan")] = r.at("reuse_of");
    grid[r.at("scan")] = r.at("fine_grid");
    history_nodes[r.at("scan")] = r.at("history_nodes");
  }
  // Spin history on: a count for each scan its engine ran (the moving scan places nodes in its
  // holds); off: none.
  for (const char* c : {"fig9-moderate", "through-slab"}) {
    const std::string on = std::string("spin history ") + c + " on ",
                      off = std::string("spin history ") + c + " off ";
    for (const char* i : {"stationary", "corrected"}) {
      EXPECT_FALSE(history_nodes[on + i].empty()) << c << i;
      EXPECT_EQ(history_nodes[off + i], "") << c << i;
    }
    EXPECT_GT(std::stoi(history_nodes[on + "corrected"]), 0) << c;
  }
  EXPECT_EQ(rows, 35);  // 15 Fig 8, 12 Fig 9, 8 spin history
  for (const char* c : {"fig9-moderate", "through-slab"})
    for (const char* i : {" on corrected", " off stationary", " off corrected"})
      EXPECT_EQ(grid[std::string("spin history ") + c + i],
                grid[std::string("spin history ") + c + " on stationary"])
          << c << i;
  // One fine grid per Fig 9 level, one for every Fig 8 initial and corrected scan.
  const char* const levels[] = {"mild", "moderate", "strong", "severe"};
  for (const std::string level : levels)
    for (const char* i : {" corrected", " uncorrected"})
      EXPECT_EQ(grid["fig9 " + level + i], grid["fig9 " + level + " stationary"]) << level << i;
  for (int k = 0; k < 5; ++k)
    for (const char* i : {" initial", " corrected"})
      EXPECT_EQ(grid["fig8 test" + std::to_string(k) + i], grid["fig8 test0 initial"]) << k << i;
  // Fig 9's stationary scan holds the same first pose at every level: it is simulated again exactly
  // when its level's grid differs from every earlier level's.
  for (int j = 1; j < 4; ++j) {
    const std::string stationary = std::string("fig9 ") + levels[j] + " stationary";
    bool same_grid_before = false;
    for (int e = 0; e < j; ++e)
      same_grid_before |=
          grid[std::string("fig9 ") + levels[e] + " stationary"] == grid[stationary];
    EXPECT_EQ(reuse.count(stationary) == 1, same_grid_before) << stationary;
  }
  // The hand-held tests start at different tremor poses: never the same plan.
  for (const char* t :
       {"fig8 test0 initial", "fig8 test1 initial", "fig8 test2 initial", "fig8 test0 corrected"})
    EXPECT_FALSE(reuse.count(t)) << t;
  for (const auto& [scan, source] : reuse)
    EXPECT_EQ(scan.find("corrected"), std::string::npos) << scan;
  // A reused scan is the source's noiseless k-space with its own noise draw: never the same bytes.
  for (const auto& [scan, source] : reuse) {
    if (scan.rfind("fig9 ", 0) != 0) continue;
    EXPECT_NE(
        slurp(dir / "fig9" / (scan.substr(5, scan.find(' ', 5) - 5) + "_stationary.nii.gz")),
        slurp(dir / "fig9" / (source.substr(5, source.find(' ', 5) - 5) + "_stationary.nii.gz")))
        << scan;
  }
  EXPECT_NE(slurp(dir / "fig8" / "test3_initial.nii.gz"),
            slurp(dir / "fig8" / "test4_initial.nii.gz"));
  EXPECT_NE(slurp(dir / "fig8" / "test0_initial.nii.gz"),
            slurp(dir / "fig8" / "test1_initial.nii.gz"));
}

// No CSV of the run (table1, the metrics, the ablation and its sweep, scans, summary, every scan
// log and its summary line) holds a NaN or an infinity: a value that does not exist says so in
// words (a held scan's delay fit reads "none").
void check_NoCsvValueIsNanOrInf(const fs::path& dir) {
  const auto bad = rf::non_finite_values(dir);
  std::string list;
  for (std::size_t i = 0; i < bad.size() && i < 20; ++i) list += "\n  " + bad[i];
  EXPECT_TRUE(bad.empty()) << bad.size() << " non-finite values:" << list;
  // The held first pose: the object never moves, so there is no delay to fit.
  EXPECT_NE(slurp(dir / "fig8" / "test0_initial.scanlog.csv").find(" delay_fit_ms=none"),
            std::string::npos);
}

// Fig 9 at every level: correction lowers the NRMSE by more than 3 SD of the noise floor, so the
// gain is not noise. Measured (quick, seed 1): uncorrected − corrected 0.0173 (mild) … 0.0816
// (moderate) against 3 SD = 0.0003 … 0.0007. The floor SD must be positive (5 draws) or the test
// says nothing, and the corrected NRMSE cannot sit far below the floor: it compares two
// independently noisy images too (measured: mild 0.0429 against the floor 0.0413 ± 0.0002).
void check_Fig9CorrectionBeatsTheNoiseFloorAtEveryLevel(const fs::path& dir) {
  const auto rows = rf::read_rows(dir / "fig9_metrics.csv");
  ASSERT_EQ(rows.size(), 4u);
  for (const auto& r : rows) {
    SCOPED_TRACE(r.at("level"));
    const double corrected = rf::cell(r, "nrmse_corrected"),
                 uncorrected = rf::cell(r, "nrmse_uncorrected"),
                 floor = rf::cell(r, "nrmse_noise_floor"),
                 floor_sd = rf::cell(r, "nrmse_noise_floor_sd");
    EXPECT_GT(floor_sd, 0.0);
    EXPECT_GT(uncorrected - corrected, 3.0 * floor_sd);
    EXPECT_GT(corrected, floor - 3.0 * floor_sd);
    EXPECT_GT(rf::cell(r, "ssim_corrected"), rf::cell(r, "ssim_uncorrected"));
  }
}

// Table I per test. Bounds (quick, seed 1, measured per test 0–4):
//   |sensor − registration| ≤ 1.0°: measured 0.30, 0.71, 0.23, 0.18, 0.39 (max 0.71, × 1.4); 1.0°
//     is also the full-size acceptance bound (the paper's largest gap is 0.84°).
//   |registration − truth| ≤ 0.35°: measured 0.14, 0.10, 0.11, 0.13, 0.17 (max 0.17, × 2.1).
//   |sensor − truth| ≤ 1.0°: measured 0.16, 0.62, 0.34, 0.05, 0.22 (max 0.62, × 1.6).
void check_Table1WithinBounds(const fs::path& dir) {
  const auto rows = rf::read_rows(dir / "table1.csv");
  ASSERT_EQ(rows.size(), 5u);
  for (const auto& r : rows) {
    SCOPED_TRACE("test " + r.at("test"));
    const double reg = rf::cell(r, "reg_angle_deg"), sensor = rf::cell(r, "sensor_angle_deg"),
                 truth = rf::cell(r, "true_angle_deg");
    EXPECT_LE(std::abs(sensor - reg), 1.0);
    EXPECT_LE(std::abs(reg - truth), 0.35);
    EXPECT_LE(std::abs(sensor - truth), 1.0);
  }
}

// A scan summary line's KEY value ("# trs=… misses=…" in a scan log).
double summary_value(const std::string& text, const std::string& key) {
  const std::size_t at = text.find(" " + key + "=");
  if (at == std::string::npos) {
    ADD_FAILURE() << key << " not in the summary line";
    return std::nan("");
  }
  return std::strtod(text.c_str() + at + key.size() + 2, nullptr);
}

// Misses and estimate ages of the virtual clock's scans (Fig 9's corrected scans in
// fig9_metrics.csv, Fig 8's corrected scans in their scan logs; 1024 TRs each). Bounds:
//   misses ≤ 2 per scan: measured 0 in every scan; 2 is the paper's count (of 7296 TRs).
//   age p50 in [8.1, 13.5] ms: measured 10.82 ms in every scan (the recorded delay file, seed 1;
//     deterministic), ± 25 %: a change of the delay model by more than a few ms shows here.
//   age max ≤ 19 ms: measured 12.50 ms (× 1.5); at full size (7296 TRs draw more of the delay
//     file's tail) Fig 9 mild's max is 18.93 ms.
void check_MissesAndAgesWithinBounds(const fs::path& dir) {
  auto check = [](const std::string& what, double trs, double misses, double p50, double max) {
    SCOPED_TRACE(what);
    EXPECT_EQ(trs, 1024);
    EXPECT_GE(misses, 0);
    EXPECT_LE(misses, 2);
    EXPECT_GE(p50, 8.1);
    EXPECT_LE(p50, 13.5);
    EXPECT_LE(p50, max);
    EXPECT_LE(max, 19.0);
  };
  for (const auto& r : rf::read_rows(dir / "fig9_metrics.csv"))
    check("fig9 " + r.at("level"), rf::cell(r, "trs"), rf::cell(r, "misses"),
          rf::cell(r, "age_p50_ms"), rf::cell(r, "age_max_ms"));
  for (int k = 0; k < 5; ++k) {
    const std::string log =
        slurp(dir / "fig8" / ("test" + std::to_string(k) + "_corrected.scanlog.csv"));
    const std::size_t at = log.find("# trs=");
    ASSERT_NE(at, std::string::npos);
    const std::string line = log.substr(at + 1);  // " trs=… misses=…"
    check("fig8 test" + std::to_string(k), summary_value(line, "trs"),
          summary_value(line, "misses"), summary_value(line, "age_p50_ms"),
          summary_value(line, "age_max_ms"));
  }
}

TEST(Reproduce, DryRunListsEveryScanWithItsPlanAndWritesNothing) {
  const fs::path dir = fs::path(PMC_BINARY_DIR) / "reproduce-dry";
  fs::remove_all(dir);
  const std::string log = dir.string() + ".log";
  const std::string cmd = std::string(PMCSIM_EXE) + " reproduce all --quick --dry-run --out " +
                          dir.string() + " > " + log + " 2>&1";
  ASSERT_EQ(WEXITSTATUS(std::system(cmd.c_str())), 0) << slurp(log);
  const std::string out = slurp(log);
  EXPECT_FALSE(fs::exists(dir));
  for (int k = 0; k < 5; ++k)
    for (const char* i : {"initial", "corrected", "final"})
      EXPECT_NE(out.find("| fig8 test" + std::to_string(k) + " " + i + " |"), std::string::npos)
          << k << i;
  for (const char* level : {"mild", "moderate", "strong", "severe"})
    for (const char* i : {"stationary", "corrected", "uncorrected"})
      EXPECT_NE(out.find(std::string("| fig9 ") + level + " " + i + " |"), std::string::npos)
          << level << i;
  EXPECT_NE(out.find("35 scans:"), std::string::npos) << out;
  EXPECT_NE(out.find("estimated CPU:"), std::string::npos) << out;
}

// Study options select scans; bad values are bad input (exit 2) naming the option.
TEST(Reproduce, DryRunSubsetsAndRejectsBadStudyOptions) {
  const std::string log = (fs::path(PMC_BINARY_DIR) / "reproduce-dry-subset.log").string();
  const std::string exe = std::string(PMCSIM_EXE) + " reproduce ";
  ASSERT_EQ(WEXITSTATUS(std::system(
                (exe + "fig8 --quick --dry-run --tests 3,4 > " + log + " 2>&1").c_str())),
            0)
      << slurp(log);
  const std::string out = slurp(log);
  EXPECT_EQ(out.find("fig8 test0"), std::string::npos) << out;
  EXPECT_NE(out.find("| fig8 test4 initial | 1024 | — |"), std::string::npos)
      << out;  // reuses test3's
  EXPECT_NE(out.find("6 scans:"), std::string::npos) << out;
  for (const char* bad :
       {"--tests 5", "--levels calm", "--node-spacing-deg 0", "--coils 0", "--effects x"}) {
    const int rc =
        std::system((exe + "all --quick --dry-run " + bad + " > " + log + " 2>&1").c_str());
    EXPECT_EQ(WEXITSTATUS(rc), 2) << bad << ": " << slurp(log);
  }
}

TEST(Reproduce, QuickWritesEveryListedFileAndAReportWithTheFiguresAndThePapersNumbers) {
  const fs::path dir = run_reproduce_quick();
  ASSERT_FALSE(HasFailure());
  check_Table1HasTheContractColumnsAndFiveTests(dir);
  check_FrameCalibrationFiles(dir);
  check_Fig9MetricsAndAblation(dir);
  check_EveryImageAndScanLogParses(dir);
  check_ReportEmbedsEveryFigureAndThePapersNumbers(dir);
  check_ScansCsvReusesOnlyIdenticalScans(dir);
  check_LoopBlockIsMeasured(dir);
  check_ProvenanceCoversEveryNumber(dir);
  check_NoCsvValueIsNanOrInf(dir);
  check_Fig9CorrectionBeatsTheNoiseFloorAtEveryLevel(dir);
  check_Table1WithinBounds(dir);
  check_MissesAndAgesWithinBounds(dir);
}

// A small `reproduce all` (Fig 8 test 3, Fig 9 mild, the ablation) with extra options.
fs::path run_small_all(const std::string& name, const std::string& options,
                       const std::string& env = "") {
  const fs::path dir = fs::path(PMC_BINARY_DIR) / name;
  fs::remove_all(dir);
  const std::string cmd = env + " " + std::string(PMCSIM_EXE) +
                          " reproduce all --quick --tests 3 --levels mild " + options + " --out " +
                          dir.string() + " > " + dir.string() + ".log 2>&1";
  EXPECT_EQ(WEXITSTATUS(std::system(cmd.c_str())), 0) << slurp(dir.string() + ".log");
  return dir;
}

// The virtual clock's delay model made slower than the recorded one (every round trip 2 ms, still
// well inside a TR, so the experiments run as designed): the model's value says 2 ms and the
// virtual clock's ages follow it. Every summary value that changes is labelled `model`; every
// `measured` one is either the same as in a run with the recorded model (same seed) or a
// real-time measurement of real processes, which does not follow the model.
TEST(Reproduce, MeasuredValuesDoNotFollowTheDelayModel) {
  const fs::path slow = fs::path(PMC_BINARY_DIR) / "reproduce-slow-delays.csv";
  {
    std::ofstream f(slow);
    f << "rtt_us\n";
    for (int i = 0; i < 100; ++i) f << "2000\n";
  }
  const fs::path base = run_small_all("reproduce-base-model", "");
  const fs::path dir = run_small_all("reproduce-slow-model", "--query-delays " + slow.string());
  ASSERT_FALSE(HasFailure());
  const auto s = read_summary(dir), b = read_summary(base);
  const auto prov = read_summary(dir, 2);
  EXPECT_EQ(s.at("query_reply_ms").rfind("2.00 (model:", 0), 0u) << s.at("query_reply_ms");
  EXPECT_EQ(prov.at("missed_updates"), "model");
  // Real-time measurements vary run to run, so they are checked against the model instead.
  EXPECT_NEAR(number(s, "loop_packets_per_s"), 300.0, 3.0);
  EXPECT_LT(number(s, "loop_query_p50_us"), 1000);  // the model says 2000
  EXPECT_LT(number(s, "loop_realtime_misses"), kRealtimeMissBound);
  EXPECT_LT(number(s, "loop_realtime_age_p50_ms"), 7.5 + 1e3 / 300.0 + 1.0);
  EXPECT_EQ(number(s, "loop_realtime_trs"), 1024);
  // The model's own value changes about 28-fold (0.07 -> 2 ms). A measured value computed through
  // the simulated loop may move a little with the estimates' age (the sensor axis: 3.90 -> 3.91°),
  // never with the model: at most 5 % here.
  int changed_model = 0;
  for (const auto& [key, value] : s) {
    ASSERT_TRUE(b.count(key)) << key;
    const std::string& p = prov.at(key);
    EXPECT_TRUE(p == "measured" || p == "model" || p == "paper") << key << ": " << p;
    const bool real_time = key.rfind("loop_", 0) == 0 || key == "wall_s";
    if (real_time || value == b.at(key)) continue;
    if (p == "model") {
      ++changed_model;
      continue;
    }
    char* end = nullptr;
    const double now = std::strtod(value.c_str(), &end),
                 before = std::strtod(b.at(key).c_str(), nullptr);
    EXPECT_TRUE(end != value.c_str() && std::abs(now - before) <= 0.05 * std::abs(before))
        << key << " is labelled " << p << " but follows the delay model: " << b.at(key) << " -> "
        << value;
  }
  EXPECT_GE(changed_model, 2);  // query_reply_ms, latency_bound_ms
}

// A measurement that cannot run (here: device and tracker started from a program that prints
// nothing) is reported as such and the rest of reproduce completes.
TEST(Reproduce, AFailedLoopMeasurementIsReportedAndTheRestCompletes) {
  const fs::path dir = run_small_all("reproduce-no-loop", "", "PMCSIM_LOOP_EXE=/bin/false");
  ASSERT_FALSE(HasFailure());
  const auto s = read_summary(dir);
  for (const char* k : kLoopKeys)
    EXPECT_EQ(s.at(k).rfind("not measured: device did not start", 0), 0u) << k << " = " << s.at(k);
  EXPECT_TRUE(fs::exists(dir / "report.html"));
  EXPECT_NE(slurp(dir / "report.html").find("not measured: device did not start"),
            std::string::npos);
}

}  // namespace

// Fig 9's corrected and uncorrected scans replay the same motion: the uncorrected one is computed
// at the corrected one's time nodes (one fill + FFT per node for both), and the result still shows
// what correction does. Coils on, so the scans are moving and have several nodes.
TEST(Reproduce, Fig9UncorrectedScanSharesTheCorrectedScansTimeNodes) {
  const fs::path dir = fs::path(PMC_BINARY_DIR) / "reproduce-shared";
  fs::remove_all(dir);
  const std::string log = dir.string() + ".log";
  const std::string cmd = std::string(PMCSIM_EXE) +
                          " reproduce fig9 --quick --levels mild --effects coils,t2star " +
                          "--coils 2 --out " + dir.string() + " > " + log + " 2>&1";
  ASSERT_EQ(WEXITSTATUS(std::system(cmd.c_str())), 0) << slurp(log);
  std::map<std::string, rf::Row> rows;
  for (const rf::Row& r : rf::read_rows(dir / "scans.csv")) rows[r.at("scan")] = r;
  ASSERT_TRUE(rows.count("fig9 mild uncorrected") && rows.count("fig9 mild corrected"));
  ASSERT_TRUE(rows["fig9 mild corrected"].count("shares_nodes_with"));
  EXPECT_EQ(rows["fig9 mild uncorrected"].at("shares_nodes_with"), "fig9 mild corrected");
  EXPECT_EQ(rows["fig9 mild corrected"].at("shares_nodes_with"), "");
  EXPECT_GT(std::stoi(rows["fig9 mild corrected"].at("nodes")), 1);
  std::string line;
  std::ifstream m(dir / "fig9_metrics.csv");
  std::getline(m, line);
  ASSERT_TRUE(std::getline(m, line));
  std::vector<std::string> c;
  std::stringstream ss(line);
  for (std::string x; std::getline(ss, x, ',');) c.push_back(x);
  ASSERT_GE(c.size(), 3u);
  EXPECT_EQ(c[0], "mild");
  EXPECT_LT(std::stod(c[1]), std::stod(c[2])) << line;  // corrected NRMSE < uncorrected
}

// Strong and severe use coarser time nodes than mild (their error budget, docs/reproduce.md); a
// study's --node-spacing-deg / --node-tolerance-deg still wins.
TEST(Reproduce, StrongAndSevereUseCoarserNodesUnlessAStudyOverridesThem) {
  const std::string log = (fs::path(PMC_BINARY_DIR) / "reproduce-dry-levels.log").string();
  auto nodes = [&](const std::string& level, const std::string& extra) {
    const std::string cmd = std::string(PMCSIM_EXE) +
                            " reproduce fig9 --quick --dry-run --effects all --levels " + level +
                            " " + extra + " > " + log + " 2>&1";
    EXPECT_EQ(WEXITSTATUS(std::system(cmd.c_str())), 0) << slurp(log);
    const std::string out = slurp(log), row = "| fig9 " + level + " corrected | 1024 | ";
    const std::size_t at = out.find(row);
    EXPECT_NE(at, std::string::npos) << out;
    return at == std::string::npos ? -1 : std::stoi(out.substr(at + row.size()));
  };
  const std::string reproduce_mild = "--node-spacing-deg 4 --node-tolerance-deg 0.4";
  for (const char* level : {"strong", "severe"}) {
    const int coarse = nodes(level, ""), fine = nodes(level, reproduce_mild);
    EXPECT_GT(coarse, 1) << level;
    EXPECT_LT(coarse, fine) << level;
  }
  EXPECT_EQ(nodes("mild", ""), nodes("mild", reproduce_mild));
}
