#include "pmc/loop/prediction.hpp"

#include <cmath>

#include "pmc/core/error.hpp"
#include "pmc/phantoms/motion.hpp"

namespace pmc::loop {
namespace {

double angle_deg(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  return a.normalized().angularDistance(b.normalized()) * 180.0 / M_PI;
}

}  // namespace

Prediction parse_prediction(const std::string& text) {
  if (text == "none") return Prediction::kNone;
  if (text == "constant-rate") return Prediction::kConstantRate;
  throw bad_input("--predict: '" + text + "' is not a prediction (expected none or constant-rate)");
}

const char* prediction_name(Prediction p) {
  return p == Prediction::kConstantRate ? "constant-rate" : "none";
}

bool RejectionGate::accepts(const TrackedPose& last, const TrackedPose& next, int updates) const {
  const double k = std::max(1, updates);
  if (max_deg > 0 && angle_deg(last.q, next.q) > k * max_deg) return false;
  if (max_mm > 0 && last.has_t && next.has_t && (next.t_mm - last.t_mm).norm() > k * max_mm)
    return false;
  return true;
}

void RejectionGate::validate() const {
  if (!(std::isfinite(max_deg) && max_deg >= 0))
    throw bad_input("--reject-deg=" + std::to_string(max_deg) + " must be a finite number >= 0");
  if (!(std::isfinite(max_mm) && max_mm >= 0))
    throw bad_input("--reject-mm=" + std::to_string(max_mm) + " must be a finite number >= 0");
}

void Predictor::observe(const TrackedPose& p) {
  if (n_ > 0 && p.t_sample_s == newest_.t_sample_s) return;
  previous_ = newest_;
  newest_ = p;
  ++n_;
}

TrackedPose Predictor::at(double t_s) const {
  if (mode_ == Prediction::kNone || n_ == 0) return newest_;
  TrackedPose out = newest_;
  const double tau = t_s - newest_.t_sample_s;
  out.t_sample_s = t_s;
  const double dt = newest_.t_sample_s - previous_.t_sample_s;
  if (newest_.has_rate) {
    out.q = (phantoms::from_rotation_vector(newest_.rate_rad_s * tau) * newest_.q).normalized();
  } else if (n_ > 1 && dt > 0) {
    // No rate in the reply (paper and extended packets): the last two estimates' rotation.
    const Eigen::AngleAxisd step(newest_.q * previous_.q.conjugate());
    out.q = (phantoms::from_rotation_vector(step.angle() * step.axis() * (tau / dt)) * newest_.q)
                .normalized();
  }
  if (newest_.has_t && n_ > 1 && previous_.has_t && dt > 0)
    out.t_mm = newest_.t_mm + (newest_.t_mm - previous_.t_mm) * (tau / dt);
  return out;
}

std::optional<Applied> CorrectionFilter::apply(const TrackedPose& est, double t_echo_s) {
  if (gate_.enabled() && have_accepted_ &&
      !gate_.accepts(last_accepted_, est, updates_since_accepted_)) {
    ++rejected_;
    return std::nullopt;
  }
  last_accepted_ = est, have_accepted_ = true, updates_since_accepted_ = 0;
  predictor_.observe(est);
  const TrackedPose at = predictor_.at(t_echo_s);
  if (!have_reference_) {
    q_t0_ = at.q;
    q_t0_unpredicted_ = est.q;
    have_reference_ = true;
    have_t_reference_ = est.has_t;
    t_t0_mm_ = at.t_mm;
  }
  Applied a;
  a.g = (at.q * q_t0_.conjugate()).normalized();
  a.g_unpredicted = (est.q * q_t0_unpredicted_.conjugate()).normalized();
  if (est.has_t && have_t_reference_) {
    a.translation = true;
    a.t_mm = at.t_mm;
    a.shift_mm = at.t_mm - a.g.toRotationMatrix() * t_t0_mm_;
  }
  return a;
}

}  // namespace pmc::loop
