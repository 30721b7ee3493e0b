#pragma once
// A tracker's rotations through the sensor-to-scanner frame X (docs/frame-calibration.md): the
// wrapped source's G becomes X·G·Xᵀ and, for a 6-DOF source, its FOV shift Δ becomes X·Δ.
#include <Eigen/Geometry>
#include <memory>

#include "pmc/seqsim/orientation.hpp"

namespace pmc::loop {

class FrameCalibratedSource final : public seqsim::OrientationSource {
 public:
  FrameCalibratedSource(std::unique_ptr<seqsim::OrientationSource> inner,
                        const Eigen::Quaterniond& x);
  Eigen::Quaterniond rotation(const seqsim::TrTiming& timing) override;
  std::string name() const override;
  bool six_dof() const override;
  Eigen::Vector3d shift_mm() const override;
  const seqsim::OrientationSource& inner() const { return *inner_; }

 private:
  std::unique_ptr<seqsim::OrientationSource> inner_;
  Eigen::Quaterniond x_;
};

std::unique_ptr<seqsim::OrientationSource> with_frame(
    std::unique_ptr<seqsim::OrientationSource> inner, const Eigen::Quaterniond& x);

}  // namespace pmc::loop
