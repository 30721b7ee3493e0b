#pragma once
// Latency prediction and the rejection gate of the tracker sources (docs/realtime.md,
// "Prediction and the rejection gate"). Both sources feed each reply they apply through the same
// two steps:
//   gate:     a pose that jumps more than max_deg / max_mm per update from the last accepted one is
//             held (not applied) and counted;
//   predict:  the accepted estimate is extrapolated from its sample time to the line's echo time —
//             constant-rate: the rotation by the reply's angular rate (q(t+τ) = exp(ω̂·τ) ⊗ q̂,
//             ω̂ in the scanner frame; without one in the reply, the rate of the last two distinct
//             estimates), the translation by the velocity of the last two distinct estimates. Its
//             residual is ½·α·τ² for an angular acceleration α.
// The sample time of an estimate is its receipt less the device's nominal latency (its filter or
// processing time and its packet's wire time): a model input, stated per kind.
#include <Eigen/Geometry>
#include <optional>
#include <string>

namespace pmc::loop {

enum class Prediction { kNone, kConstantRate };
// "none" | "constant-rate"; anything else throws pmc::Error naming --predict.
Prediction parse_prediction(const std::string& text);
const char* prediction_name(Prediction p);

// One applied estimate: absolute rotation q̂ (scanner from device), its angular rate and
// translation when the reply carries them, and its sample time on the scan's clock.
struct TrackedPose {
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  bool has_rate = false;
  Eigen::Vector3d rate_rad_s = Eigen::Vector3d::Zero();
  bool has_t = false;
  Eigen::Vector3d t_mm = Eigen::Vector3d::Zero();
  double t_sample_s = 0;
};

struct RejectionGate {
  double max_deg = 0;  // 0: no limit on the rotation's jump
  double max_mm = 0;   // 0: no limit on the translation's jump
  bool enabled() const { return max_deg > 0 || max_mm > 0; }
  // Whether `next` is within the limits of `last` (the last accepted), `updates` updates later
  // (the limits scale with the updates since, so that motion slower than the limit is followed
  // after a rejection).
  bool accepts(const TrackedPose& last, const TrackedPose& next, int updates) const;
  // Throws pmc::Error naming --reject-deg / --reject-mm unless both are finite and ≥ 0.
  void validate() const;
};

class Predictor {
 public:
  explicit Predictor(Prediction mode = Prediction::kNone) : mode_(mode) {}
  // A newly accepted estimate (a repeat of the newest, same sample time, changes nothing).
  void observe(const TrackedPose& p);
  // The newest estimate extrapolated to t_s (itself with kNone or before any estimate).
  TrackedPose at(double t_s) const;
  Prediction mode() const { return mode_; }
  bool has_estimate() const { return n_ > 0; }

 private:
  Prediction mode_;
  int n_ = 0;
  TrackedPose newest_, previous_;
};

// What both tracker sources do with each reply they apply: the gate, the prediction to the echo,
// the reference R̂(t₀) and t̂₀ (from the same estimate, predicted to the first echo), G and the FOV
// shift Δ = t̂ − G·t̂₀ (a reply without a translation holds Δ).
struct Applied {
  Eigen::Quaterniond g = Eigen::Quaterniond::Identity();
  Eigen::Quaterniond g_unpredicted = Eigen::Quaterniond::Identity();
  bool translation = false;                        // Δ is new (else: held)
  Eigen::Vector3d t_mm = Eigen::Vector3d::Zero();  // t̂ at the echo
  Eigen::Vector3d shift_mm = Eigen::Vector3d::Zero();
};

class CorrectionFilter {
 public:
  explicit CorrectionFilter(Prediction predict = Prediction::kNone, RejectionGate gate = {})
      : gate_(gate), predictor_(predict) {}
  void next_update() { ++updates_since_accepted_; }  // once per TR, before apply()
  // The estimate applied to the line echoing at t_echo_s; nullopt when the gate rejects it (the
  // source holds G and Δ), counted.
  std::optional<Applied> apply(const TrackedPose& estimate, double t_echo_s);
  bool have_reference() const { return have_reference_; }
  int rejected() const { return rejected_; }

 private:
  RejectionGate gate_;
  Predictor predictor_;
  TrackedPose last_accepted_;
  bool have_accepted_ = false;
  int updates_since_accepted_ = 0;
  int rejected_ = 0;
  bool have_reference_ = false, have_t_reference_ = false;
  Eigen::Quaterniond q_t0_ = Eigen::Quaterniond::Identity();  // R̂(t₀), predicted to t₀
  Eigen::Quaterniond q_t0_unpredicted_ = Eigen::Quaterniond::Identity();
  Eigen::Vector3d t_t0_mm_ = Eigen::Vector3d::Zero();
};

}  // namespace pmc::loop
