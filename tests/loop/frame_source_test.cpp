// loop::FrameCalibratedSource: the wrapped source's G becomes X·G·Xᵀ and its FOV shift X·Δ,
// checked against the composition written out with rotation matrices.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "pmc/loop/frame_source.hpp"

namespace {

// A 6-DOF source that reports a different G and Δ each TR.
class Scripted final : public pmc::seqsim::OrientationSource {
 public:
  Eigen::Quaterniond rotation(const pmc::seqsim::TrTiming& t) override {
    last_ = t.tr;
    return Eigen::Quaterniond(
        Eigen::AngleAxisd(0.1 + 0.05 * t.tr, Eigen::Vector3d(1, 2, -0.5 + t.tr).normalized()));
  }
  std::string name() const override { return "scripted"; }
  bool six_dof() const override { return true; }
  Eigen::Vector3d shift_mm() const override { return {1.0 + last_, -2.0, 0.5 * last_}; }

 private:
  int last_ = 0;
};

}  // namespace

TEST(FrameSource, AppliesXGXtAndXDelta) {
  const Eigen::Matrix3d x =
      Eigen::AngleAxisd(0.03, Eigen::Vector3d(0.3, -0.2, 1).normalized()).toRotationMatrix();
  pmc::loop::FrameCalibratedSource framed(std::make_unique<Scripted>(), Eigen::Quaterniond(x));
  Scripted reference;
  EXPECT_TRUE(framed.six_dof());
  EXPECT_EQ(framed.name(), "scripted+frame");
  for (int tr = 0; tr < 5; ++tr) {
    const pmc::seqsim::TrTiming t{tr, 0.01 * tr, 0.01 * tr + 0.004};
    const Eigen::Matrix3d g = reference.rotation(t).toRotationMatrix();
    const Eigen::Vector3d delta = reference.shift_mm();
    const Eigen::Matrix3d expected_g = x * g * x.transpose();
    const Eigen::Vector3d expected_delta = x * delta;
    const Eigen::Matrix3d got_g = framed.rotation(t).toRotationMatrix();
    const Eigen::Vector3d got_delta = framed.shift_mm();
    EXPECT_LT((got_g - expected_g).cwiseAbs().maxCoeff(), 1e-12) << tr;
    EXPECT_LT((got_delta - expected_delta).cwiseAbs().maxCoeff(), 1e-12) << tr;
    // Not the other composition (Xᵀ·G·X): the test tells the two apart.
    EXPECT_GT((got_g - x.transpose() * g * x).cwiseAbs().maxCoeff(), 1e-4) << tr;
  }
}

TEST(FrameSource, IdentityFrameChangesNothingAndThreeDofStaysThreeDof) {
  auto none = pmc::seqsim::make_no_correction();
  pmc::loop::FrameCalibratedSource framed(pmc::seqsim::make_no_correction(),
                                          Eigen::Quaterniond::Identity());
  EXPECT_FALSE(framed.six_dof());
  const pmc::seqsim::TrTiming t{0, 0, 0.004};
  EXPECT_LT(framed.rotation(t).angularDistance(none->rotation(t)), 1e-15);
  EXPECT_EQ(framed.shift_mm(), Eigen::Vector3d::Zero());
}
