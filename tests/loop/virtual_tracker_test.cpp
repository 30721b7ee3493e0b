// The virtual-clock closed loop: real parser, store and query protocol on a simulated clock.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "pmc/core/error.hpp"
#include "pmc/firmware/packet.hpp"
#include "pmc/loop/scan_log.hpp"
#include "pmc/loop/virtual_tracker.hpp"

namespace pmc::loop {
namespace {

// 300 Hz on a device clock running 2000 ppm slow (as the board's default): the packet phase then
// drifts against the 7.5 ms TR grid instead of repeating every 4 TRs.
constexpr double kRate = 300.0 * (1 - 2000e-6);
constexpr double kFilt_s = 0.9e-3;
constexpr double kWire36_s = 36 * 10 / 460800.0;
constexpr double kWire45_s = 45 * 10 / 460800.0;
constexpr double kTr_s = 7.5e-3;

// A device rotating slowly about an oblique axis, starting 5 s before the scan.
PacketProducer fake_device(bool extended) {
  auto k = std::make_shared<long>(-long(5 * kRate));
  return [k, extended]() {
    const double t = double((*k)++) / kRate;
    const Eigen::Vector3d axis = Eigen::Vector3d(0.3, -0.5, 0.8).normalized();
    const Eigen::Quaterniond q(Eigen::AngleAxisd(0.2 * std::sin(0.7 * t) + 0.1, axis));
    firmware::PacketData d{};
    d.q_wxyz[0] = float(q.w());
    d.q_wxyz[1] = float(q.x());
    d.q_wxyz[2] = float(q.y());
    d.q_wxyz[3] = float(q.z());
    d.seq = uint16_t(*k);
    d.device_time_us = uint32_t((t + 5) * 1e6);
    WirePacket w;
    w.q_wxyz = {d.q_wxyz[0], d.q_wxyz[1], d.q_wxyz[2], d.q_wxyz[3]};
    w.t_sample_s = t;
    w.n_bytes = extended ? firmware::encode_extended(d, w.bytes.data())
                         : firmware::encode_paper(d, w.bytes.data());
    w.t_sent_s = t + kFilt_s + (extended ? kWire45_s : kWire36_s);
    return w;
  };
}

VirtualTrackerSettings exact_settings() {
  VirtualTrackerSettings s;
  s.delay = QueryDelayModel::parametric(0.2, 0.0);
  s.tr_s = kTr_s;
  return s;
}

std::vector<TrRecord> run(VirtualTrackerSource& src, int n) {
  for (int tr = 0; tr < n; ++tr)
    src.rotation(seqsim::TrTiming{tr, tr * kTr_s, tr * kTr_s + 3.76e-3});
  return src.records();
}

bool was_sent(const VirtualTrackerSource& src, const std::array<float, 4>& q) {
  const auto& sent = src.sent_quaternions();
  return std::any_of(sent.begin(), sent.end(), [&](const std::array<float, 4>& s) {
    return std::memcmp(s.data(), q.data(), sizeof(float) * 4) == 0;
  });
}

TEST(VirtualTracker, AppliedQuaternionsAreBitIdenticalToSentPackets) {
  VirtualTrackerSource src(fake_device(true), exact_settings());
  const auto recs = run(src, 2000);
  for (const auto& r : recs) {
    ASSERT_EQ(r.status, tracker::EstimateStatus::kOk) << "tr " << r.tr;
    ASSERT_TRUE(was_sent(src, r.q_wxyz)) << "tr " << r.tr;
  }
  EXPECT_EQ(src.parser_counters().rejected, 0u);
  EXPECT_GT(src.parser_counters().good_extended, 5u * 300u);
}

TEST(VirtualTracker, AgeDistributionMatchesTheAnalyticModel) {
  // Query right after the update; the server reads its store 0.1 ms later, so the newest packet's
  // sample is uniformly 0..1/300 s older than (t_query + 0.1 ms − t_filt − t_wire), and the reply
  // is applied one TR after the query:  age = TR − 0.1 ms + t_filt + t_wire + U/300.
  VirtualTrackerSource src(fake_device(false), exact_settings());
  auto recs = run(src, 3000);
  std::vector<double> ages;
  for (const auto& r : recs) ages.push_back(r.age_ms);
  std::sort(ages.begin(), ages.end());
  const double base_ms = (kTr_s - 0.1e-3 + kFilt_s + kWire36_s) * 1e3;
  const double p50_expected = base_ms + 0.5e3 / kRate;
  const double max_expected = base_ms + 1e3 / kRate;
  EXPECT_NEAR(ages[ages.size() / 2], p50_expected, 0.5);
  EXPECT_NEAR(ages.back(), max_expected, 0.5);
  EXPECT_LE(ages.back(), max_expected + 1e-6);
}

TEST(VirtualTracker, LateQueriesShrinkTheTrTerm) {
  auto early = exact_settings();
  auto late = exact_settings();
  late.query_offset_ms = 6.0;
  VirtualTrackerSource a(fake_device(false), early), b(fake_device(false), late);
  auto ra = run(a, 2000), rb = run(b, 2000);
  double ma = 0, mb = 0;
  for (std::size_t i = 1; i < ra.size(); ++i) ma += ra[i].age_ms, mb += rb[i].age_ms;
  ma /= double(ra.size() - 1);
  mb /= double(rb.size() - 1);
  EXPECT_NEAR(ma - mb, 6.0, 0.3);
  for (const auto& r : rb) EXPECT_FALSE(r.miss);
}

TEST(VirtualTracker, RepliesLaterThanTheNextUpdateAreMissesAndHold) {
  auto s = exact_settings();
  s.delay.long_probability = 0.05;  // 8–20 ms: always later than the next update at TR 7.5 ms
  VirtualTrackerSource src(fake_device(false), s);
  auto recs = run(src, 4000);
  int misses = 0;
  for (std::size_t i = 1; i < recs.size(); ++i) {
    if (!recs[i].miss) continue;
    ++misses;
    // Hold policy: the previous orientation is kept.
    EXPECT_EQ(std::memcmp(recs[i].q_wxyz.data(), recs[i - 1].q_wxyz.data(), 16), 0);
    EXPECT_GT(recs[i].age_ms, recs[i - 1].age_ms);
  }
  // Each long delay (p = 0.05 per query) costs exactly one update: the late reply is discarded.
  EXPECT_GT(misses, 4000 * 0.05 * 0.6);
  EXPECT_LT(misses, 4000 * 0.05 * 1.4);
}

TEST(VirtualTracker, CorruptedLinkBytesShowInTheCountersAndNeverReachTheGradients) {
  auto s = exact_settings();
  s.link.byte_error_rate = 2e-3;
  VirtualTrackerSource src(fake_device(true), s);
  auto recs = run(src, 3000);
  const auto& c = src.parser_counters();
  EXPECT_GT(c.rejected_crc + c.resync_bytes, 0u);
  for (const auto& r : recs) ASSERT_TRUE(was_sent(src, r.q_wxyz));
}

TEST(VirtualTracker, SameSeedSameRecords) {
  auto s = exact_settings();
  s.delay.jitter_mean_ms = 0.3;
  s.delay.long_probability = 0.01;
  s.link.byte_error_rate = 1e-3;
  VirtualTrackerSource a(fake_device(true), s), b(fake_device(true), s);
  auto ra = run(a, 1500), rb = run(b, 1500);
  ASSERT_EQ(ra.size(), rb.size());
  for (std::size_t i = 0; i < ra.size(); ++i) {
    ASSERT_EQ(std::memcmp(ra[i].q_wxyz.data(), rb[i].q_wxyz.data(), 16), 0);
    ASSERT_EQ(ra[i].miss, rb[i].miss);
  }
}

TEST(ScanLog, SummaryLineHasTheContractKeys) {
  ScanLogSummary s;
  s.trs = 3;
  const std::string line = s.line();
  for (const char* key : {"trs=", " misses=", " age_p50_ms=", " age_p999_ms=", " age_max_ms=",
                          " err_rms_deg=", " err_max_deg=", " delay_fit_ms=", " t_err_rms_mm="})
    EXPECT_NE(line.find(key), std::string::npos) << key;
}

// The FOV shift's columns: a 6-DOF truth-corrected scan applies the ideal shift (t_err 0); a 3-DOF
// one applies none, and its t_err is the shift it left, (I − G)·c + d − G·d₀ written out here.
TEST(ScanLog, FovShiftColumnsAndTheirError) {
  seqsim::Protocol p = seqsim::preset_protocol("quick");
  const Eigen::Vector3d c(5, -7, 3);
  std::vector<phantoms::PoseSample> samples;
  for (double t = 0; t < 40; t += 0.01) {
    phantoms::PoseSample s;
    s.t_s = t;
    s.pose.q_scanner_from_object = Eigen::Quaterniond(
        Eigen::AngleAxisd(0.05 * std::sin(t), Eigen::Vector3d(1, 2, 0.5).normalized()));
    s.pose.d_mm = Eigen::Vector3d(0.3, -0.2, 0.1) * t;
    samples.push_back(s);
  }
  const phantoms::Trajectory motion(samples, c);
  const double t0 = seqsim::tr_timing(p, 0).t_echo_s;
  auto truth = seqsim::make_truth_correction(motion, t0);
  const auto six = build_scan_log(seqsim::plan_scan(p, motion, *truth, 6), nullptr, "TRUTH");
  auto truth3 = seqsim::make_truth_correction(motion, t0);
  const seqsim::ScanPlan plan3 = seqsim::plan_scan(p, motion, *truth3, 3);
  const auto three = build_scan_log(plan3, nullptr, "TRUTH");
  const phantoms::Pose p0 = motion.at(t0);
  double max_left = 0;
  for (size_t i = 0; i < six.size(); ++i) {
    ASSERT_LE(six[i].t_err_mm, 1e-9) << i;
    ASSERT_EQ(three[i].applied_t_mm, Eigen::Vector3d::Zero());
    const Eigen::Matrix3d& G = plan3.lines[i].G;
    const Eigen::Vector3d left =
        (Eigen::Matrix3d::Identity() - G) * c + plan3.lines[i].pose.d_mm - G * p0.d_mm;
    ASSERT_NEAR(three[i].t_err_mm, left.norm(), 1e-9) << i;
    max_left = std::max(max_left, left.norm());
  }
  EXPECT_GT(max_left, 1.0);
  const ScanLogSummary s = summarize_scan_log(three, motion);
  EXPECT_GT(s.t_err_rms_mm, 0.5);
  EXPECT_LE(summarize_scan_log(six, motion).t_err_rms_mm, 1e-9);
  const std::string path =
      (std::filesystem::temp_directory_path() / "pmc_scanlog_fov_shift.csv").string();
  write_scan_log(path, six, summarize_scan_log(six, motion));
  std::ifstream f(path);
  std::string header;
  std::getline(f, header);
  EXPECT_NE(header.find(",miss,applied_t_mm_x,applied_t_mm_y,applied_t_mm_z,t_err_mm"),
            std::string::npos)
      << header;
  std::filesystem::remove(path);
}

// A scan whose object never moves has no delay to fit, and one without tracker replies no ages:
// the summary line says "none", never "nan", so a parser of the line never reads a NaN.
TEST(ScanLog, SummaryLineSaysNoneForValuesThatDoNotExist) {
  ScanLogSummary s;
  s.trs = 3;
  s.age_p50_ms = s.age_p999_ms = s.age_max_ms = s.delay_fit_ms =
      std::numeric_limits<double>::quiet_NaN();
  const std::string line = s.line();
  EXPECT_NE(line.find(" delay_fit_ms=none"), std::string::npos) << line;
  EXPECT_NE(line.find(" age_p50_ms=none"), std::string::npos) << line;
  EXPECT_EQ(line.find("nan"), std::string::npos) << line;
  s.delay_fit_ms = 16.5;
  EXPECT_NE(s.line().find(" delay_fit_ms=16.50"), std::string::npos) << s.line();
}

}  // namespace
}  // namespace pmc::loop

namespace pmc::loop {
namespace {

std::vector<double> rows_of(const std::string& path) {
  std::ifstream f(path);
  std::vector<double> v;
  for (std::string line; std::getline(f, line);)
    if (!line.empty() && line[0] >= '0' && line[0] <= '9') v.push_back(std::stod(line));
  return v;
}

// The default model is the distribution recorded in the repository, compiled in row for row.
TEST(QueryDelays, DefaultModelIsTheRecordedFile) {
  const auto file = rows_of(std::string(PMC_SOURCE_DIR) + "/data/query_delay_us.csv");
  const QueryDelayModel m;
  ASSERT_TRUE(m.recorded);
  ASSERT_GT(file.size(), 1000u);
  EXPECT_EQ(*m.recorded, file);
  double mean = 0;
  for (double x : file) mean += x;
  EXPECT_NEAR(m.mean_ms(), mean / double(file.size()) * 1e-3, 1e-9);
}

// Every draw is one of the recorded round trips, the same ones for the same seed.
TEST(QueryDelays, DrawsAreRecordedValuesAndFollowTheSeed) {
  QueryDelayModel m;
  m.recorded = std::make_shared<const std::vector<double>>(std::vector<double>{100, 250, 9000});
  std::mt19937_64 a(7), b(7), c(8);
  std::vector<double> da, db, dc;
  for (int i = 0; i < 300; ++i) {
    da.push_back(m.sample_ms(a));
    db.push_back(m.sample_ms(b));
    dc.push_back(m.sample_ms(c));
  }
  EXPECT_EQ(da, db);
  EXPECT_NE(da, dc);
  int slow = 0;
  for (double d : da) {
    EXPECT_TRUE(d == 0.1 || d == 0.25 || d == 9.0) << d;
    slow += d == 9.0;
  }
  EXPECT_GT(slow, 60);
  EXPECT_LT(slow, 140);
}

// A recorded 9 ms round trip is later than the next update at TR 7.5 ms: every such draw is a miss.
TEST(QueryDelays, ARecordedDelayLongerThanATrIsAMiss) {
  auto s = exact_settings();
  s.delay.recorded = std::make_shared<const std::vector<double>>(std::vector<double>{9000});
  VirtualTrackerSource src(fake_device(false), s);
  const auto recs = run(src, 200);
  for (std::size_t i = 1; i < recs.size(); ++i) EXPECT_TRUE(recs[i].miss) << i;
}

TEST(QueryDelays, BadFilesAreBadInputNamingTheRow) {
  const std::string dir = std::string(PMC_BINARY_DIR) + "/query-delays-test";
  std::filesystem::create_directories(dir);
  const std::pair<const char*, const char*> cases[] = {{"noheader.csv", "120\n"},
                                                       {"neg.csv", "rtt_us\n120\n-3\n"},
                                                       {"text.csv", "rtt_us\nabc\n"},
                                                       {"empty.csv", "# only a comment\nrtt_us\n"},
                                                       {"nan.csv", "rtt_us\nnan\n"}};
  for (const auto& [name, text] : cases) {
    const std::string p = dir + "/" + name;
    std::ofstream(p) << text;
    try {
      read_query_delays(p);
      ADD_FAILURE() << name;
    } catch (const pmc::Error& e) {
      EXPECT_NE(std::string(e.what()).find(p), std::string::npos) << e.what();
    }
  }
  const std::string good = dir + "/good.csv";
  std::ofstream(good) << "# comment\nrtt_us\n80.5\n120\n";
  EXPECT_EQ(*read_query_delays(good), (std::vector<double>{80.5, 120}));
  EXPECT_THROW(read_query_delays(dir + "/missing.csv"), pmc::Error);
}

}  // namespace
}  // namespace pmc::loop
