// End-to-end closed loop on the virtual clock: device (firmware on the virtual board) → packets →
// real parser/store/protocol → G → k-space → image, judged against stationary scans.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include "experiments/experiment.hpp"
#include "loop_util.hpp"
#include "pmc/recon/compare.hpp"

namespace pmc::experiments {
namespace {

using loop_test::fig9_timing_protocol;
using loop_test::nrmse;

Eigen::Quaterniond rot(double deg, Eigen::Vector3d axis) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(deg * M_PI / 180, axis.normalized()));
}

// A reference pose far from identity, then two moves about different, non-commuting axes.
phantoms::Trajectory two_axis_motion(double duration_s) {
  const Eigen::Quaterniond a0 = rot(12, {0.3, 1, -0.4});
  const Eigen::Quaterniond a1 = rot(6, {1, 0.2, 0}) * a0;
  const Eigen::Quaterniond a2 = rot(-5, {0.1, -0.3, 1}) * a1;
  std::vector<phantoms::PoseSample> s;
  auto at = [&](double frac, const Eigen::Quaterniond& q) {
    s.push_back({frac * duration_s, {q, Eigen::Vector3d::Zero()}});
  };
  at(0.0, a0);
  at(0.30, a0);
  at(0.34, a1);
  at(0.60, a1);
  at(0.64, a2);
  at(1.0, a2);
  return phantoms::Trajectory(s, Eigen::Vector3d::Zero());  // pivot at the isocentre
}

ScanSpec spec_for(const seqsim::Protocol& p, const phantoms::Trajectory& m, Correction c) {
  ScanSpec s;
  s.protocol = p;
  s.motion = m;
  s.correction = c;
  s.engine.physics.effects = seqsim::Effects::none();  // scanner-frame effects off
  s.engine.resources.threads = 2;
  s.seed = 3;
  return s;
}

TEST(ClosedLoop, NonIdentityMountAndReferenceNonCommutingMovesCorrectToStationary) {
  const seqsim::Protocol p = seqsim::preset_protocol("quick");
  const auto motion = two_axis_motion(p.scan_duration_s());  // moves of 6° and 5°, ~0.3 s each
  const auto phantom = phantoms::make_phantom("pineapple");
  // The device's default mount B is a 20° rotation about an oblique axis: non-identity.
  const auto b =
      board::DeviceConfig::defaults(board::Imperfections::kCalibratable).q_object_from_device;
  ASSERT_GT(Eigen::AngleAxisd(b).angle(), 0.1);
  const auto stationary = run_scan(spec_for(p, held_pose(motion, 0.0), Correction::kNone), phantom);
  auto truth_spec = spec_for(p, motion, Correction::kTruth);
  const auto truth = run_scan(truth_spec, phantom);
  auto tracker_spec = spec_for(p, motion, Correction::kTracker);
  tracker_spec.imperfections = board::Imperfections::kCalibratable;
  const auto tracked = run_scan(tracker_spec, phantom);
  const auto uncorrected = run_scan(spec_for(p, motion, Correction::kNone), phantom);
  const double e_truth = nrmse(truth.image, stationary.image);
  const double e_tracker = nrmse(tracked.image, stationary.image);
  const double e_none = nrmse(uncorrected.image, stationary.image);
  std::printf("NRMSE vs stationary at A(t0): truth %.2e, tracker %.4f, uncorrected %.4f\n", e_truth,
              e_tracker, e_none);
  EXPECT_LE(e_truth, 1e-3);
  EXPECT_GE(e_none, 0.05);
  EXPECT_LE(e_tracker, e_none / 5);
  ASSERT_TRUE(tracked.counters.has_value());
  EXPECT_GT(tracked.counters->good, 1000u);
}

TEST(ClosedLoop, Fig9ModerateTrackerCorrectionBeatsUncorrectedByFive) {
  const seqsim::Protocol p = fig9_timing_protocol();
  // The scenario's rotations about the isocentre: its 3–4 mm pivot offset leaves a translation that
  // no orientation-only correction removes (with it: truth 0.049, tracker 0.051, none 0.188).
  const auto scenario = phantoms::make_scenario("fig9-moderate", p.scan_duration_s(), 1);
  const phantoms::Trajectory motion(scenario.samples(), Eigen::Vector3d::Zero());
  const auto phantom = phantoms::make_phantom("pineapple");
  const auto stationary = run_scan(spec_for(p, held_pose(motion, 0.0), Correction::kNone), phantom);
  const auto truth = run_scan(spec_for(p, motion, Correction::kTruth), phantom);
  const auto tracked = run_scan(spec_for(p, motion, Correction::kTracker), phantom);
  const auto uncorrected = run_scan(spec_for(p, motion, Correction::kNone), phantom);
  const double e_truth = nrmse(truth.image, stationary.image);
  const double e_tracker = nrmse(tracked.image, stationary.image);
  const double e_none = nrmse(uncorrected.image, stationary.image);
  std::printf("fig9-moderate NRMSE: truth %.4f, tracker %.4f, uncorrected %.4f; %s\n", e_truth,
              e_tracker, e_none, tracked.summary.line().c_str());
  EXPECT_LE(e_tracker, e_none / 5);
  EXPECT_LT(e_truth, e_tracker);
  EXPECT_EQ(tracked.summary.trs, 7296);
}

TEST(ClosedLoop, SameSeedSameSamples) {
  const seqsim::Protocol p = seqsim::preset_protocol("quick");
  const auto motion = phantoms::make_scenario("fig9-mild", p.scan_duration_s(), 2);
  const auto phantom = phantoms::make_phantom("pineapple");
  auto s = spec_for(p, motion, Correction::kTracker);
  s.engine.physics.effects =
      seqsim::Effects::parse("noise,t2star");  // pose-independent: no pose bins
  const auto a = run_scan(s, phantom);
  const auto b = run_scan(s, phantom);
  ASSERT_EQ(a.kspace.data.size(), b.kspace.data.size());
  EXPECT_EQ(std::memcmp(a.kspace.data.data(), b.kspace.data.data(),
                        a.kspace.data.size() * sizeof(a.kspace.data[0])),
            0);
}

}  // namespace
}  // namespace pmc::experiments
