#include "pmc/loop/frame_source.hpp"

#include "pmc/core/error.hpp"

namespace pmc::loop {

FrameCalibratedSource::FrameCalibratedSource(std::unique_ptr<seqsim::OrientationSource> inner,
                                             const Eigen::Quaterniond& x)
    : inner_(std::move(inner)), x_(x.normalized()) {
  if (!inner_) throw internal_error("FrameCalibratedSource: no source to wrap");
}

Eigen::Quaterniond FrameCalibratedSource::rotation(const seqsim::TrTiming& timing) {
  return (x_ * inner_->rotation(timing) * x_.conjugate()).normalized();
}

std::string FrameCalibratedSource::name() const { return inner_->name() + "+frame"; }

bool FrameCalibratedSource::six_dof() const { return inner_->six_dof(); }

Eigen::Vector3d FrameCalibratedSource::shift_mm() const { return x_ * inner_->shift_mm(); }

std::unique_ptr<seqsim::OrientationSource> with_frame(
    std::unique_ptr<seqsim::OrientationSource> inner, const Eigen::Quaterniond& x) {
  return std::make_unique<FrameCalibratedSource>(std::move(inner), x);
}

}  // namespace pmc::loop
