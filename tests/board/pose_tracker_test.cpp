// The optical and navigator tracker kinds (board::PoseTracker, docs/trackers.md): what their pose
// packets carry against the true pose written out here (x_O = R_om·x_m + b under x_S = A(x_O − c)
// + c + d), the noise, rate and latency on the wire, the clock packets, occlusions, determinism and
// the kinds' flags.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "pmc/board/pose_tracker.hpp"
#include "pmc/core/error.hpp"
#include "pmc/firmware/packet.hpp"

using namespace pmc;
using namespace pmc::board;

namespace {

constexpr double kDeg = M_PI / 180;
const Eigen::Vector3d kPivot(4, -6, 9);

// 10° about an oblique axis and a drift over 20 s, about kPivot.
phantoms::Trajectory motion() {
  std::vector<phantoms::PoseSample> s;
  for (double t = 0; t <= 20.0; t += 0.005) {
    phantoms::PoseSample p;
    p.t_s = t;
    p.pose.q_scanner_from_object = Eigen::Quaterniond(
        Eigen::AngleAxisd(10 * kDeg * std::sin(0.3 * t), Eigen::Vector3d(1, 2, -1).normalized()));
    p.pose.d_mm = Eigen::Vector3d(0.2, -0.1, 0.3) * t;
    s.push_back(p);
  }
  return phantoms::Trajectory(std::move(s), kPivot);
}

Eigen::Vector3d rotation_vector(const Eigen::Quaterniond& q) {
  const Eigen::AngleAxisd aa(q.w() < 0 ? Eigen::Quaterniond(-q.coeffs()) : q);
  return aa.angle() * aa.axis();
}

struct Decoded {
  double t_sample, t_sent_end;
  firmware::PacketData pose;
  bool has_clock;
  firmware::ClockData clock;
};

// Every packet until scan time t_end, decoded from its bytes (the CRC checked by the decoders).
std::vector<Decoded> run(PoseTracker& tr, double t_end) {
  std::vector<Decoded> out;
  while (tr.next_sample_time_s() < t_end) {
    const EmittedPacket e = tr.next();
    Decoded d{e.sample_time_s, e.send_end_time_s, {}, e.has_clock, {}};
    EXPECT_TRUE(firmware::decode_pose(e.bytes.data(), &d.pose));
    EXPECT_EQ(e.size, firmware::kPosePacketBytes + (e.has_clock ? firmware::kClockPacketBytes : 0));
    if (e.has_clock) {
      EXPECT_TRUE(firmware::decode_clock(e.bytes.data() + firmware::kPosePacketBytes, &d.clock));
    }
    out.push_back(d);
  }
  return out;
}

}  // namespace

// Without noise, the reported pose is the true marker pose through the cross-calibration; the
// shift a sequence derives from it (Δ = t̂ − G·t̂₀) is the object's own (I − G)·c + d − G·d₀ up to
// the calibration's rotation of it — the marker's mount cancels.
TEST(PoseTracker, ReportsTheMarkerPoseThroughTheCrossCalibration) {
  PoseTrackerConfig c = PoseTrackerConfig::defaults(TrackerKind::kOptical, 3);
  c.noise_mm = c.noise_deg = 0;
  c.occlusion_rate_hz = 0;
  const phantoms::Trajectory m = motion();
  PoseTracker tr(c, m);
  const auto packets = run(tr, 12.0);
  ASSERT_GT(packets.size(), 1000u);
  // The calibration error is within its stated bound.
  EXPECT_LE(Eigen::AngleAxisd(c.cal_rotation).angle(), 0.1 * kDeg);
  EXPECT_LE(c.cal_translation_mm.norm(), 0.2);
  EXPECT_GT(Eigen::AngleAxisd(c.cal_rotation).angle(), 0.0);
  const Decoded* first = nullptr;
  double worst_shift = 0;
  for (const Decoded& d : packets) {
    if (d.t_sample < 0) continue;
    const phantoms::Pose p = m.at(d.t_sample);
    const Eigen::Matrix3d A = p.q_scanner_from_object.toRotationMatrix();
    const Eigen::Quaterniond r_true = p.q_scanner_from_object * c.q_object_from_marker;
    const Eigen::Vector3d t_true = A * (c.marker_offset_mm - kPivot) + kPivot + p.d_mm;
    const Eigen::Quaterniond r_rep(d.pose.q_wxyz[0], d.pose.q_wxyz[1], d.pose.q_wxyz[2],
                                   d.pose.q_wxyz[3]);
    const Eigen::Vector3d t_rep(d.pose.t_mm[0], d.pose.t_mm[1], d.pose.t_mm[2]);
    ASSERT_LE(r_rep.angularDistance(c.cal_rotation * r_true), 1e-6);
    ASSERT_LE((t_rep - (c.cal_rotation * t_true + c.cal_translation_mm)).norm(), 1e-4);
    ASSERT_EQ(d.pose.pose_flags, firmware::kPoseFlagTranslationValid);
    if (!first) first = &d;
    // The sequence's shift from the reported poses against the object's true one.
    const Eigen::Quaterniond r0(first->pose.q_wxyz[0], first->pose.q_wxyz[1], first->pose.q_wxyz[2],
                                first->pose.q_wxyz[3]);
    const Eigen::Vector3d t0(first->pose.t_mm[0], first->pose.t_mm[1], first->pose.t_mm[2]);
    const Eigen::Matrix3d G = (r_rep * r0.conjugate()).toRotationMatrix();
    const phantoms::Pose p0 = m.at(first->t_sample);
    const Eigen::Matrix3d Gt = (p.q_scanner_from_object * p0.q_scanner_from_object.conjugate())
                                   .normalized()
                                   .toRotationMatrix();
    const Eigen::Vector3d truth =
        (Eigen::Matrix3d::Identity() - Gt) * kPivot + p.d_mm - Gt * p0.d_mm;
    // C·Δ_true plus (I − G)·e: the calibration's translation leaves only what G turns of it.
    const Eigen::Vector3d want =
        c.cal_rotation * truth + (Eigen::Matrix3d::Identity() - G) * c.cal_translation_mm;
    worst_shift = std::max(worst_shift, (t_rep - G * t0 - want).norm());
  }
  EXPECT_LE(worst_shift, 1e-3);  // the marker's mount cancels
}

// The per-axis noise has the stated SD (2000 poses of a held object: ±10 % at 3σ of the SD's
// sampling error), and its mean is zero.
TEST(PoseTracker, NoiseHasTheStatedSdPerAxis) {
  PoseTrackerConfig c = PoseTrackerConfig::defaults(TrackerKind::kNavigator, 5);
  c.rate_hz = 100;
  const phantoms::Trajectory still({{0.0, {}}, {100.0, {}}}, kPivot);
  PoseTracker tr(c, still);
  const auto packets = run(tr, 15.0);
  std::vector<Eigen::Vector3d> rot, tra;
  for (const Decoded& d : packets) {
    const Eigen::Quaterniond q(d.pose.q_wxyz[0], d.pose.q_wxyz[1], d.pose.q_wxyz[2],
                               d.pose.q_wxyz[3]);
    rot.push_back(rotation_vector(q.normalized()) / kDeg);
    tra.push_back(Eigen::Vector3d(d.pose.t_mm[0], d.pose.t_mm[1], d.pose.t_mm[2]));
  }
  ASSERT_GE(rot.size(), 2000u);
  for (int axis = 0; axis < 3; ++axis) {
    double s_r = 0, s_t = 0, m_r = 0, m_t = 0;
    for (size_t i = 0; i < rot.size(); ++i) m_r += rot[i][axis], m_t += tra[i][axis];
    m_r /= double(rot.size()), m_t /= double(rot.size());
    for (size_t i = 0; i < rot.size(); ++i)
      s_r += std::pow(rot[i][axis] - m_r, 2), s_t += std::pow(tra[i][axis] - m_t, 2);
    s_r = std::sqrt(s_r / double(rot.size() - 1)), s_t = std::sqrt(s_t / double(rot.size() - 1));
    EXPECT_NEAR(s_r, c.noise_deg, 0.1 * c.noise_deg) << axis;
    EXPECT_NEAR(s_t, c.noise_mm, 0.1 * c.noise_mm) << axis;
    EXPECT_NEAR(m_r, 0, 4 * c.noise_deg / std::sqrt(double(rot.size()))) << axis;
    EXPECT_NEAR(m_t, 0, 4 * c.noise_mm / std::sqrt(double(rot.size()))) << axis;
  }
}

// Samples at the rate, each packet's last byte at sample + latency + its bytes on the wire, the
// device time stamp its sample's, a clock packet (device time of scan 0 = the pre-roll) once a
// second with its own send time; the navigator's interval.
TEST(PoseTracker, RateLatencyAndClockPacketsOnTheWire) {
  for (const TrackerKind kind : {TrackerKind::kOptical, TrackerKind::kNavigator}) {
    PoseTrackerConfig c = PoseTrackerConfig::defaults(kind, 1);
    c.occlusion_rate_hz = 0;
    PoseTracker tr(c, motion());
    const auto packets = run(tr, 10.0);
    const double byte_s = 10.0 / c.baud;
    int clocks = 0;
    for (size_t i = 0; i < packets.size(); ++i) {
      const Decoded& d = packets[i];
      EXPECT_NEAR(d.t_sample, double(i) / c.rate_hz - c.pre_roll_s, 1e-9);
      EXPECT_EQ(d.pose.device_time_us,
                std::uint32_t(std::llround((d.t_sample + c.pre_roll_s) * 1e6)));
      const double pose_end = d.t_sample + c.latency_s + firmware::kPosePacketBytes * byte_s;
      EXPECT_NEAR(d.t_sent_end, pose_end + (d.has_clock ? firmware::kClockPacketBytes * byte_s : 0),
                  1e-9);
      if (d.has_clock) {
        ++clocks;
        EXPECT_EQ(d.clock.scan0_device_time_us, std::uint32_t(std::llround(c.pre_roll_s * 1e6)));
        EXPECT_EQ(d.clock.flags, firmware::kClockFlagScan0Valid);
        EXPECT_EQ(d.clock.device_time_us,
                  std::uint32_t(std::llround((pose_end + c.pre_roll_s) * 1e6)));
        EXPECT_EQ(d.clock.seq, std::uint16_t(d.pose.seq + 1));  // one sequence counter
      }
      if (i > 0) {
        EXPECT_EQ(d.pose.seq,
                  std::uint16_t(packets[i - 1].pose.seq + (packets[i - 1].has_clock ? 2 : 1)));
      }
    }
    EXPECT_EQ(clocks, 15) << tracker_kind_name(kind);  // 15 s from power-up, one a second
  }
}

// Occlusions remove the stated share of samples: episodes at rate λ of mean length L hide a
// fraction λL/(1 + λL) of the time (±30 % over 600 s), and the sequence counter has no gaps
// (nothing was sent, so nothing was lost).
TEST(PoseTracker, OcclusionsHideTheStatedShareAndLoseNothing) {
  PoseTrackerConfig c = PoseTrackerConfig::defaults(TrackerKind::kOptical, 9);
  c.occlusion_rate_hz = 0.2;
  c.occlusion_mean_s = 0.5;
  const phantoms::Trajectory still({{0.0, {}}, {1000.0, {}}}, kPivot);
  PoseTracker tr(c, still);
  const auto packets = run(tr, 595.0);
  const double share =
      double(tr.occluded_samples()) / double(tr.occluded_samples() + packets.size());
  const double expected =
      c.occlusion_rate_hz * c.occlusion_mean_s / (1 + c.occlusion_rate_hz * c.occlusion_mean_s);
  EXPECT_NEAR(share, expected, 0.3 * expected);
  double longest_gap = 0;
  for (size_t i = 1; i < packets.size(); ++i) {
    longest_gap = std::max(longest_gap, packets[i].t_sample - packets[i - 1].t_sample);
    ASSERT_EQ(packets[i].pose.seq,
              std::uint16_t(packets[i - 1].pose.seq + (packets[i - 1].has_clock ? 2 : 1)));
  }
  EXPECT_GT(longest_gap, 0.5);
}

TEST(PoseTracker, DeterministicForASeedAndDifferentForAnother) {
  auto bytes = [](std::uint64_t seed) {
    PoseTracker tr(PoseTrackerConfig::defaults(TrackerKind::kOptical, seed), motion());
    std::vector<std::uint8_t> all;
    while (tr.next_sample_time_s() < 3.0) {
      const EmittedPacket e = tr.next();
      all.insert(all.end(), e.bytes.begin(), e.bytes.begin() + std::ptrdiff_t(e.size));
    }
    return all;
  };
  EXPECT_EQ(bytes(4), bytes(4));
  EXPECT_NE(bytes(4), bytes(5));
}

TEST(PoseTracker, KindsAndTheirFlags) {
  EXPECT_EQ(parse_tracker_kind("optical"), TrackerKind::kOptical);
  EXPECT_EQ(parse_tracker_kind("navigator"), TrackerKind::kNavigator);
  EXPECT_EQ(parse_tracker_kind("vectorient"), TrackerKind::kVectorient);
  EXPECT_THROW(parse_tracker_kind("camera"), pmc::Error);
  TrackerKindOptions o;
  o.rate_hz = 60;
  EXPECT_THROW(o.check(), pmc::Error);  // vectorient has no --rate-hz
  o.kind = TrackerKind::kOptical;
  EXPECT_EQ(o.pose_config(1, 5).rate_hz, 60);
  o.interval_s = 1;
  EXPECT_THROW(o.check(), pmc::Error);  // optical has no --interval-s
  o = {};
  o.kind = TrackerKind::kNavigator;
  o.interval_s = 0.25;
  o.latency_ms = 40;
  const PoseTrackerConfig n = o.pose_config(1, 5);
  EXPECT_EQ(n.rate_hz, 4);
  EXPECT_DOUBLE_EQ(n.latency_s, 0.04);
  o.rate_hz = 4;
  EXPECT_THROW(o.check(), pmc::Error);  // navigator has no --rate-hz
  for (double bad : {0.0, -1.0, 1e9}) {
    TrackerKindOptions b;
    b.kind = TrackerKind::kOptical;
    b.rate_hz = bad;
    EXPECT_THROW(b.pose_config(1, 5), pmc::Error) << bad;
  }
  TrackerKindOptions neg;
  neg.kind = TrackerKind::kOptical;
  neg.noise_mm = -0.1;
  EXPECT_THROW(neg.pose_config(1, 5), pmc::Error);
}
