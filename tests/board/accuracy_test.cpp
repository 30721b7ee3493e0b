// The filter's acceptance bounds on the virtual board with --imperfections calibratable, judged as
// correction uses the estimate: R̂(t)·R̂(t₀)ᵀ against A(t)·A(t₀)ᵀ, t₀ = scan time 0.
#include <gtest/gtest.h>

#include <cstdio>

#include "board_util.hpp"
#include "pmc/firmware/gains.hpp"

namespace pmc::board {
namespace {

using test::kDeg;

const Eigen::Quaterniond kPose0 = test::about({0.3, -1.0, 0.4}, 25);

double rms_deg(const test::Record& r, double t_from, double t_to) {
  double ss = 0;
  int n = 0;
  for (std::size_t i = r.i0; i < r.packets.size(); ++i) {
    const double t = r.packets[i].sample_time_s;
    if (t < t_from || t > t_to) continue;
    ss += r.rel_error(i).squaredNorm();
    ++n;
  }
  return std::sqrt(ss / n) / kDeg;
}

TEST(Accuracy, StaticRmsAfterStartup) {
  const auto traj = test::sampled(20, [](double) {
    return phantoms::Pose{kPose0, Eigen::Vector3d::Zero()};
  });
  const auto r = test::run(test::calibratable(), traj, 20);
  const double rms = rms_deg(r, 0, 20);
  // Absolute error about B0 at 4 s after power-up (scan time −1 s with the 5 s pre-roll).
  const std::size_t k = r.index_at(-1.0);
  const Eigen::Quaterniond e = r.est(k) * r.truth(k).conjugate();
  const Eigen::AngleAxisd aa(e.w() < 0 ? Eigen::Quaterniond(-e.coeffs()) : e);
  const double about_b0_deg = std::abs((aa.axis() * aa.angle()).z()) / kDeg;
  std::printf(
      "static: relative RMS %.4f deg; absolute about B0 at 4 s after power-up %.4f deg (total "
      "%.4f)\n",
      rms, about_b0_deg, aa.angle() / kDeg);
  EXPECT_LE(rms, 0.1);
  EXPECT_LT(about_b0_deg, 0.5);
}

TEST(Accuracy, WobbleFifteenDegreesTwentyDpsPeak) {
  const double f_hz = 20.0 / (15.0 * 2 * M_PI);  // 15° amplitude, 20 dps peak rate
  const Eigen::Vector3d axis = Eigen::Vector3d(0.8, 0.3, 0.5).normalized();
  const auto traj = test::sampled(40, [&](double t) {
    const double a = t < 0 ? 0 : 15.0 * std::sin(2 * M_PI * f_hz * t);
    return phantoms::Pose{test::about(axis, a) * kPose0, Eigen::Vector3d::Zero()};
  });
  const double rms = rms_deg(test::run(test::calibratable(), traj, 40), 0, 40);
  std::printf("wobble +-15 deg, 20 dps peak: RMS %.4f deg\n", rms);
  EXPECT_LE(rms, 0.3);
}

struct Step {
  double angle_deg;
  Eigen::Vector3d axis;
};

// Table I's rotations (registration column; test 4's axis as phantoms' fig8-test4).
const Step kTableI[] = {{13.56, {-0.064, 0.110, -0.992}},
                        {28.59, {0.006, -0.193, 0.981}},
                        {28.46, {-0.304, 0.359, -0.883}},
                        {4.08, {-0.018, 1.000, 0.012}},
                        {14.96, {0.004, -1.0, -0.011}}};

TEST(Accuracy, TableISteps) {
  constexpr double kT0 = 2, kMove = 2, kEnd = kT0 + kMove;
  int test_no = 0;
  for (const Step& s : kTableI) {
    const auto base = test::step(s.axis, s.angle_deg, kT0, kMove, kEnd + 21);
    std::vector<phantoms::PoseSample> samples = base.samples();
    for (auto& p : samples) p.pose.q_scanner_from_object = p.pose.q_scanner_from_object * kPose0;
    const auto r =
        test::run(test::calibratable(7 + test_no), phantoms::Trajectory(samples), kEnd + 21);
    const Eigen::Vector3d e2 = r.rel_error(r.index_at(kEnd + 2)),
                          e20 = r.rel_error(r.index_at(kEnd + 20));
    const double perp2 = e2.head<2>().norm() / kDeg, b0_2 = std::abs(e2.z()) / kDeg,
                 b0_20 = std::abs(e20.z()) / kDeg;
    std::printf(
        "Table I test %d (%.2f deg): +2 s: perp %.3f, about B0 %.3f deg; +20 s: about B0 %.3f "
        "deg\n",
        test_no, s.angle_deg, perp2, b0_2, b0_20);
    EXPECT_LE(perp2, 0.3) << "test " << test_no;
    EXPECT_LE(b0_2, 0.5) << "test " << test_no;
    EXPECT_LE(b0_20, 0.2) << "test " << test_no;
    ++test_no;
  }
}

// With the calibrated attitude model (default) and with the integral feedback alone.
void bias_tracking(bool attitude_model) {
  constexpr double kMoveEnd = 4;
  const auto base = test::step({1, 0.2, 0}, 60, 2, 2, kMoveEnd + 61);
  std::vector<phantoms::PoseSample> samples = base.samples();
  for (auto& p : samples) p.pose.q_scanner_from_object = p.pose.q_scanner_from_object * kPose0;
  DeviceConfig cfg = test::calibratable(11);
  if (!attitude_model) {
    cfg.calibration = run_calibration(
        cfg.board, scanner_for_board(phantoms::ScannerGeometry::defaults(), cfg.board.mech));
    cfg.calibration->gyro = GyroBiasFit{};
  }
  const auto r = test::run(cfg, phantoms::Trajectory(samples), kMoveEnd + 61);
  const auto& before = r.packets[r.index_at(1.9)];
  auto bias_error = [&](double t, bool along) {
    const std::size_t i = r.index_at(t);
    const EmittedPacket& p = r.packets[i];
    const Eigen::Vector3d b0_d = (r.truth(i).conjugate() * Eigen::Vector3d::UnitZ()).normalized();
    const Eigen::Vector3d e = (p.gyro_bias_est_rad_s - p.gyro_bias_true_rad_s) / kDeg;
    return along ? std::abs(e.dot(b0_d)) : (e - e.dot(b0_d) * b0_d).norm();
  };
  const auto& after = r.packets[r.index_at(kMoveEnd + 0.1)];
  const double change = (after.gyro_bias_true_rad_s - before.gyro_bias_true_rad_s).norm() / kDeg;
  const double perp10 = bias_error(kMoveEnd + 10, false), along60 = bias_error(kMoveEnd + 60, true);
  std::printf(
      "%s: bias change %.3f dps; error perp to B0 at +10 s %.4f dps; along B0 at +10 s %.4f, +60 s "
      "%.4f dps\n",
      attitude_model ? "attitude model" : "integral only", change, perp10,
      bias_error(kMoveEnd + 10, true), along60);
  EXPECT_GT(change, 2.0);  // the move really changed the bias
  EXPECT_LT(perp10, 0.05);
  EXPECT_LT(along60, 0.05);
}

TEST(Accuracy, OrientationDependentBiasTrackedWithAttitudeModel) { bias_tracking(true); }
TEST(Accuracy, OrientationDependentBiasTrackedByIntegralFeedbackAlone) { bias_tracking(false); }

// 0.5 m/s² at 2 Hz along B0 for 10 s, with the default vibration. The board's noise does not depend
// on the motion, so a run without the acceleration (same seed) has the same noise: the difference
// between the two is the error the acceleration causes; the total error against the truth is shown
// too.
struct AccelResult {
  double caused_rms_deg, total_rms_deg;
};

AccelResult accel_run(firmware::GravityMode mode) {
  const double amp_mm = 0.5 / std::pow(2 * M_PI * 2.0, 2) * 1e3;
  auto traj = [&](bool shake) {
    return test::sampled(13, [=](double t) {
      const double d =
          (shake && t >= 2 && t <= 12) ? amp_mm * std::sin(2 * M_PI * 2.0 * (t - 2)) : 0.0;
      return phantoms::Pose{kPose0, Eigen::Vector3d(0, 0, d)};
    });
  };
  DeviceConfig cfg = test::calibratable(5);
  cfg.filter.gravity_mode = mode;
  const auto shaken = test::run(cfg, traj(true), 13), still = test::run(cfg, traj(false), 13);
  double ss = 0;
  int n = 0;
  for (std::size_t i = shaken.index_at(2); i < shaken.packets.size(); ++i, ++n)
    ss += std::pow(shaken.est(i).angularDistance(still.est(i)), 2);
  return {std::sqrt(ss / n) / kDeg, rms_deg(shaken, 2, 13)};
}

TEST(Accuracy, CompensationBeatsPlainMahonyUnderAccelerationAlongB0) {
  const AccelResult plain = accel_run(firmware::GravityMode::kPlainMahony);
  const AccelResult comp = accel_run(firmware::GravityMode::kCompensated);
  const AccelResult exact = accel_run(firmware::GravityMode::kExactProjection);
  std::printf(
      "0.5 m/s^2 at 2 Hz along B0, error caused (RMS): plain %.5f, compensated %.5f, exact %.5f "
      "deg;"
      " total vs truth: %.4f, %.4f, %.4f deg\n",
      plain.caused_rms_deg, comp.caused_rms_deg, exact.caused_rms_deg, plain.total_rms_deg,
      comp.total_rms_deg, exact.total_rms_deg);
  EXPECT_GE(plain.caused_rms_deg, 5 * comp.caused_rms_deg);
  EXPECT_GE(plain.caused_rms_deg, 5 * exact.caused_rms_deg);
  EXPECT_LT(comp.total_rms_deg, plain.total_rms_deg);
}

}  // namespace
}  // namespace pmc::board

namespace pmc::board {
namespace {

// Eq. 4 from the board's own noise: the direction variance of calibrated static samples taken
// during a scan (vibration included, as the paper measured it) against the gyro's ARW.
TEST(Accuracy, Eq4GainBoundFromBoardNoise) {
  const auto traj = test::sampled(10, [](double) {
    return phantoms::Pose{kPose0, Eigen::Vector3d::Zero()};
  });
  DeviceConfig cfg = test::calibratable(3);
  DeviceEmulator dev(cfg, traj,
                     scanner_for_board(phantoms::ScannerGeometry::defaults(), cfg.board.mech));
  std::vector<Eigen::Vector3d> mag, acc;
  while (dev.next_sample_time_s() < 10) {
    const EmittedPacket p = dev.next();
    if (p.sample_time_s < 0) continue;
    firmware::RawSample raw{};
    for (int i = 0; i < 9; ++i) raw.raw[i] = p.data.raw[i];
    const firmware::SensorVectors v = firmware::sensor_vectors(dev.config().filter, raw);
    mag.push_back(Eigen::Vector3d(v.mag.x, v.mag.y, v.mag.z).normalized());
    acc.push_back(Eigen::Vector3d(v.accel.x, v.accel.y, v.accel.z).normalized());
  }
  auto variance = [](const std::vector<Eigen::Vector3d>& u) {
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const auto& x : u) mean += x;
    mean.normalize();
    double ss = 0;
    for (const auto& x : u) ss += std::pow(std::acos(std::clamp(x.dot(mean), -1.0, 1.0)), 2);
    return ss / double(u.size());
  };
  const float arw = float(cfg.board.gyro.noise_density_dps_per_sqrt_hz * kDeg), ts = 1.0f / 300;
  const float k_mag = firmware::eq4_gain_per_s(arw, float(std::sqrt(variance(mag))), ts);
  const float k_acc = firmware::eq4_gain_per_s(arw, float(std::sqrt(variance(acc))), ts);
  std::printf(
      "Eq. 4 bound during a scan: B0 loop k1 < %.3f 1/s (set %.2f), gravity loop k2 < %.5f 1/s "
      "(set %.2f)\n",
      double(k_mag), double(cfg.filter.k_b0_per_s), double(k_acc),
      double(cfg.filter.k_gravity_per_s));
  EXPECT_GT(k_mag, 0.5f * cfg.filter.k_b0_per_s);  // k1 sits near the bound, not orders above it
  EXPECT_LT(k_acc, k_mag);
}

}  // namespace
}  // namespace pmc::board
