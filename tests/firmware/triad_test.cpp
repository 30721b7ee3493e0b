// Eq. 1: R(q̂) = Hᵀ·M recovers the orientation from noiseless B0 and gravity observations.
#include <gtest/gtest.h>

#include <random>

#include "pmc/firmware/triad.hpp"
#include "test_util.hpp"

namespace pmc::firmware {
namespace {

double max_error_rad(const Eigen::Vector3d& b0_s, const Eigen::Vector3d& g_s, int n,
                     unsigned seed) {
  Mat3 h{};
  EXPECT_TRUE(make_reference_frame(test::from_eigen(b0_s), test::from_eigen(g_s), &h));
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.5, 2.0);
  double worst = 0;
  for (int i = 0; i < n; ++i) {
    const Eigen::Quaterniond q_true = Eigen::Quaterniond::UnitRandom();
    // At rest the accelerometer reads −g; the magnetometer reads B0; any magnitude.
    const Eigen::Vector3d a_d = q_true.conjugate() * (-g_s) * (9.81 * u(rng));
    const Eigen::Vector3d m_d = q_true.conjugate() * b0_s * (3.0 * u(rng));
    Quat q{};
    EXPECT_TRUE(orientation_from_vectors(h, test::from_eigen(a_d), test::from_eigen(m_d), &q));
    worst = std::max(worst, test::to_eigen(q).angularDistance(q_true));
  }
  return worst;
}

TEST(Eq1, RecoversThousandRandomOrientationsIdentityH) {
  EXPECT_LT(max_error_rad({0, 0, 1}, {0, -1, 0}, 1000, 1), 1e-5);
}

TEST(Eq1, IdentityHForNominalScanner) {
  Mat3 h{};
  ASSERT_TRUE(make_reference_frame({0, 0, 1}, {0, -1, 0}, &h));
  EXPECT_FLOAT_EQ(h.row[0].x, 1.0f);
  EXPECT_FLOAT_EQ(h.row[1].y, 1.0f);
  EXPECT_FLOAT_EQ(h.row[2].z, 1.0f);
}

TEST(Eq1, RecoversThousandRandomOrientationsGeneralH) {
  // B0 and gravity neither along axes nor orthogonal: R = HᵀM, not M = RH.
  const Eigen::Vector3d b0 = Eigen::Vector3d(0.3, -0.2, 0.93).normalized();
  const Eigen::Vector3d g = Eigen::Vector3d(0.4, -0.9, 0.35).normalized();
  EXPECT_LT(max_error_rad(b0, g, 1000, 2), 1e-5);
}

TEST(Eq1, DegenerateInputsRejected) {
  Mat3 h{};
  EXPECT_FALSE(make_reference_frame({0, 0, 1}, {0, 0, -2}, &h));
  ASSERT_TRUE(make_reference_frame({0, 0, 1}, {0, -1, 0}, &h));
  Quat q = kQuatIdentity;
  EXPECT_FALSE(orientation_from_vectors(h, {0, 0, 1}, {0, 0, 3}, &q));
  EXPECT_FALSE(orientation_from_vectors(h, {0, 1, 0}, {0, 0, 0}, &q));
  EXPECT_FLOAT_EQ(q.w, 1.0f);
}

}  // namespace
}  // namespace pmc::firmware
