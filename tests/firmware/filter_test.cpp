// The complementary filter on ideal sensors: convergence, bias tracking, Eq. 3 compensation.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "pmc/firmware/gains.hpp"
#include "synthetic.hpp"

namespace pmc::firmware {
namespace {

constexpr double kDeg = M_PI / 180;

FilterSettings running_settings(GravityMode mode) {
  FilterSettings s = kDefaultFilterSettings;
  s.startup_enabled = false;
  s.gravity_mode = mode;
  return s;
}

TEST(Filter, StartupGivesBiasAndOrientation) {
  const test::Synthetic world{{0, 0, 1}, {0, 1, 0}, {0.02, -0.03, 0.01}};
  const Eigen::Quaterniond q_true(Eigen::AngleAxisd(1.0, Eigen::Vector3d(1, -2, 0.5).normalized()));
  FilterState st{};
  filter_init(&st, kDefaultFilterSettings);
  for (int i = 0; i < 300 * 4 + 1; ++i)
    filter_update_vectors(&st, kDefaultFilterSettings, world.at(q_true, {0, 0, 0}));
  EXPECT_EQ(st.phase, FilterPhase::kRunning);
  EXPECT_NEAR(st.gyro_bias_rad_s.x, 0.02, 1e-5);
  EXPECT_NEAR(st.gyro_bias_rad_s.y, -0.03, 1e-5);
  EXPECT_LT(test::to_eigen(st.q_scanner_from_device).angularDistance(q_true), 1e-4);
}

TEST(Filter, WithoutStartupConvergesSlowlyAboutB0) {
  // From identity and zero bias; the about-B0 part only converges through the slow gravity loop.
  const FilterSettings s = running_settings(GravityMode::kCompensated);
  const test::Synthetic world{{0, 0, 1}, {0, 1, 0}, {0.01, 0.005, -0.008}};
  const Eigen::Quaterniond q_true(
      Eigen::AngleAxisd(0.5, Eigen::Vector3d(0.2, 0.3, 1).normalized()));
  FilterState st{};
  filter_init(&st, s);
  double t_below_half_deg = -1;
  for (int i = 0; i < 300 * 120; ++i) {
    filter_step(&st, s, world.at(q_true, {0, 0, 0}));
    const double err = test::to_eigen(st.q_scanner_from_device).angularDistance(q_true);
    if (err < 0.5 * kDeg && t_below_half_deg < 0) t_below_half_deg = i / 300.0;
    if (err >= 0.5 * kDeg) t_below_half_deg = -1;
  }
  std::printf("no start-up: error < 0.5 deg for good after %.1f s\n", t_below_half_deg);
  EXPECT_GT(t_below_half_deg, 5.0);    // slow: the gravity loop has a 10 s time constant
  EXPECT_LT(t_below_half_deg, 100.0);  // but it converges
}

TEST(Filter, TracksConstantBias) {
  const FilterSettings s = running_settings(GravityMode::kCompensated);
  const test::Synthetic world{{0, 0, 1}, {0, 1, 0}, {0.05, -0.04, 0.03}};
  const Eigen::Quaterniond q_true(Eigen::AngleAxisd(0.8, Eigen::Vector3d(1, 1, 0).normalized()));
  FilterState st{};
  filter_init(&st, s);
  st.q_scanner_from_device = test::from_eigen(q_true);
  for (int i = 0; i < 300 * 120; ++i) filter_step(&st, s, world.at(q_true, {0, 0, 0}));
  EXPECT_NEAR(st.gyro_bias_rad_s.x, 0.05, 0.05 * kDeg);
  EXPECT_NEAR(st.gyro_bias_rad_s.y, -0.04, 0.05 * kDeg);
  EXPECT_NEAR(st.gyro_bias_rad_s.z, 0.03, 0.05 * kDeg);
}

// Peak error while the device is held still and accelerated along B0 (sinusoid, 2 Hz, 0.05 g).
double peak_error_under_b0_acceleration(GravityMode mode) {
  const FilterSettings s = running_settings(mode);
  const test::Synthetic world;
  const Eigen::Quaterniond q_true(
      Eigen::AngleAxisd(0.4, Eigen::Vector3d(0.3, 1, 0.2).normalized()));
  FilterState st{};
  filter_init(&st, s);
  st.q_scanner_from_device = test::from_eigen(q_true);
  double worst = 0;
  for (int i = 0; i < 300 * 10; ++i) {
    const double a_g = 0.5 / 9.80665 * std::sin(2 * M_PI * 2.0 * i / 300.0);
    filter_step(&st, s, world.at(q_true, {0, 0, 0}, {0, 0, a_g}));
    worst = std::max(worst, test::to_eigen(st.q_scanner_from_device).angularDistance(q_true));
  }
  return worst;
}

TEST(Filter, CompensationRejectsAccelerationAlongB0) {
  const double plain = peak_error_under_b0_acceleration(GravityMode::kPlainMahony);
  const double comp = peak_error_under_b0_acceleration(GravityMode::kCompensated);
  const double exact = peak_error_under_b0_acceleration(GravityMode::kExactProjection);
  std::printf("peak error: plain %.5f deg, compensated %.5f deg, exact %.5f deg\n", plain / kDeg,
              comp / kDeg, exact / kDeg);
  EXPECT_GT(plain, 1e-3 * kDeg);
  EXPECT_LT(comp * 5, plain);
  EXPECT_LT(exact * 5, plain);
}

TEST(Filter, ExactProjectionErrorIsAlongMeasuredB0) {
  FilterSettings s = running_settings(GravityMode::kExactProjection);
  s.k_b0_per_s = 0;  // isolate the gravity term
  s.ki_b0_per_s2 = 0;
  const test::Synthetic world;
  const Eigen::Quaterniond q_true(
      Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 0.5, 0.2).normalized()));
  FilterState st{};
  filter_init(&st, s);
  st.q_scanner_from_device = test::from_eigen(
      q_true * Eigen::Quaterniond(Eigen::AngleAxisd(0.05, Eigen::Vector3d::UnitX())));
  const SensorVectors v = world.at(q_true, {0, 0, 0});
  filter_step(&st, s, v);
  const Eigen::Vector3d e = test::to_eigen(st.last_error), m = test::to_eigen(v.mag).normalized();
  EXPECT_GT(e.norm(), 0);
  EXPECT_LT(e.cross(m).norm(), 1e-6 * e.norm() + 1e-9);
}

TEST(Filter, BadConfigKeepsIdentity) {
  FilterSettings s = kDefaultFilterSettings;
  s.gravity_scanner = {0, 0, -1};  // parallel to B0
  FilterState st{};
  filter_init(&st, s);
  EXPECT_EQ(st.phase, FilterPhase::kBadConfig);
  filter_update_vectors(&st, s, test::Synthetic{}.at(Eigen::Quaterniond::Identity(), {0.1, 0, 0}));
  EXPECT_FLOAT_EQ(st.q_scanner_from_device.w, 1.0f);
}

TEST(Gains, Eq4BoundAndDamping) {
  // ARW 0.005 dps/√s, direction noise 0.003 deg, 300 Hz.
  const float arw = 0.005f * float(kDeg), sigma = 0.003f * float(kDeg), ts = 1.0f / 300;
  EXPECT_NEAR(eq4_gain_per_update(arw, sigma, ts), (0.005 * 0.005) / (0.003 * 0.003) / 300, 1e-6);
  EXPECT_NEAR(eq4_gain_per_s(arw, sigma, ts), (0.005 * 0.005) / (0.003 * 0.003), 1e-3);
  EXPECT_NEAR(integral_gain_for_damping(1.0f, 1.0f), 0.25f, 1e-6);
}

}  // namespace
}  // namespace pmc::firmware
