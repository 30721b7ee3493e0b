#include <gtest/gtest.h>

#include <random>

#include "pmc/firmware/vector_math.hpp"
#include "test_util.hpp"

namespace pmc::firmware {
namespace {

TEST(VectorMath, RotateMatchesEigenHamilton) {
  std::mt19937 rng(3);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Quaterniond qe = Eigen::Quaterniond::UnitRandom();
    const Eigen::Vector3d v = Eigen::Vector3d::Random();
    const Eigen::Vector3d expected = qe * v;  // Eigen's q*v is R(q)·v (Hamilton)
    const Vec3 got = rotate(test::from_eigen(qe), test::from_eigen(v));
    EXPECT_NEAR(got.x, expected.x(), 1e-5);
    EXPECT_NEAR(got.y, expected.y(), 1e-5);
    EXPECT_NEAR(got.z, expected.z(), 1e-5);
    const Vec3 back = rotate_inverse(test::from_eigen(qe), got);
    EXPECT_NEAR(back.x, v.x(), 1e-5);
  }
}

TEST(VectorMath, ProductIsHamiltonWFirst) {
  // i ⊗ j = k in Hamilton's convention.
  const Quat k = q_mul({0, 1, 0, 0}, {0, 0, 1, 0});
  EXPECT_FLOAT_EQ(k.w, 0.0f);
  EXPECT_FLOAT_EQ(k.z, 1.0f);
  const Eigen::Quaterniond a = Eigen::Quaterniond::UnitRandom(),
                           b = Eigen::Quaterniond::UnitRandom();
  const Quat p = q_mul(test::from_eigen(a), test::from_eigen(b));
  EXPECT_LT(test::to_eigen(p).angularDistance(a * b), 1e-5);
}

TEST(VectorMath, MatrixRoundTrip) {
  for (int i = 0; i < 500; ++i) {
    const Eigen::Quaterniond qe = Eigen::Quaterniond::UnitRandom();
    const Quat q = test::from_eigen(qe);
    const Mat3 m = matrix_from_quat(q);
    const Eigen::Matrix3d me = qe.toRotationMatrix();
    for (int r = 0; r < 3; ++r) {
      EXPECT_NEAR(m.row[r].x, me(r, 0), 1e-5);
      EXPECT_NEAR(m.row[r].y, me(r, 1), 1e-5);
      EXPECT_NEAR(m.row[r].z, me(r, 2), 1e-5);
    }
    EXPECT_LT(test::to_eigen(quat_from_matrix(m)).angularDistance(qe), 2e-5);
  }
}

TEST(VectorMath, RotationVector) {
  const Eigen::Quaterniond qe(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 2).normalized()));
  const Vec3 r = rotation_vector(test::from_eigen(qe));
  EXPECT_NEAR(r.x, 0.7 / 3, 1e-6);
  EXPECT_NEAR(r.y, 1.4 / 3, 1e-6);
  const Vec3 neg =
      rotation_vector({-float(qe.w()), -float(qe.x()), -float(qe.y()), -float(qe.z())});
  EXPECT_NEAR(neg.z, 1.4 / 3, 1e-6);
}

TEST(VectorMath, NormalizeRejectsZeroAndNaN) {
  Vec3 out{7, 7, 7};
  EXPECT_FALSE(normalize({0, 0, 0}, &out));
  EXPECT_FALSE(normalize({NAN, 1, 0}, &out));
  EXPECT_FLOAT_EQ(out.x, 7.0f);
  EXPECT_TRUE(normalize({3, 0, 4}, &out));
  EXPECT_FLOAT_EQ(out.z, 0.8f);
}

}  // namespace
}  // namespace pmc::firmware
