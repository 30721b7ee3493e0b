// Latency prediction and the rejection gate (loop/include/pmc/loop/prediction.hpp,
// docs/realtime.md "Prediction and the rejection gate"): the extrapolation against rotations of
// constant rate written out here, and a planted jump through the virtual loop.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <memory>

#include "experiments/experiment.hpp"
#include "pmc/core/error.hpp"
#include "pmc/firmware/packet.hpp"
#include "pmc/loop/prediction.hpp"
#include "pmc/loop/virtual_tracker.hpp"

namespace pmc::loop {
namespace {

constexpr double kDeg = M_PI / 180;

// A rotation of constant rate ω (scanner frame) from q0: q(t) = exp(ω·t) ⊗ q0.
Eigen::Quaterniond spin(const Eigen::Vector3d& w, double t, const Eigen::Quaterniond& q0) {
  const double a = w.norm() * t;
  return Eigen::Quaterniond(Eigen::AngleAxisd(a, w.normalized())) * q0;
}

const Eigen::Vector3d kOmega = Eigen::Vector3d(0.3, -0.2, 0.5);  // rad/s, ≈ 34°/s
const Eigen::Quaterniond kQ0(Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 1, 0).normalized()));

TEST(Prediction, ConstantRateIsExactForARotationOfConstantRate) {
  Predictor p(Prediction::kConstantRate);
  const double t_s = 1.234, tau = 0.0167;
  p.observe({spin(kOmega, t_s, kQ0), true, kOmega, true, Eigen::Vector3d(1, 2, 3), t_s});
  EXPECT_LE(p.at(t_s + tau).q.angularDistance(spin(kOmega, t_s + tau, kQ0)), 1e-12);
  // Without a rate in the reply, the last two estimates give it: exact too for a constant rate.
  Predictor h(Prediction::kConstantRate);
  const Eigen::Vector3d v(0.5, -1.0, 2.0);  // mm/s
  for (double t : {t_s - 1.0 / 300, t_s})
    h.observe({spin(kOmega, t, kQ0), false, {}, true, Eigen::Vector3d(1, 2, 3) + v * t, t});
  EXPECT_LE(h.at(t_s + tau).q.angularDistance(spin(kOmega, t_s + tau, kQ0)), 1e-9);
  EXPECT_LE((h.at(t_s + tau).t_mm - (Eigen::Vector3d(1, 2, 3) + v * (t_s + tau))).norm(), 1e-9);
  // None: the newest estimate as it is; a repeat of it changes nothing.
  Predictor none(Prediction::kNone);
  none.observe({kQ0, true, kOmega, false, {}, t_s});
  EXPECT_EQ(none.at(t_s + tau).q.coeffs(), kQ0.coeffs());
  EXPECT_EQ(parse_prediction("constant-rate"), Prediction::kConstantRate);
  EXPECT_THROW(parse_prediction("kalmann"), pmc::Error);
}

// The residual of constant-rate prediction under a constant angular acceleration α is ½·α·τ².
TEST(Prediction, ResidualUnderAccelerationIsHalfAlphaTauSquared) {
  const Eigen::Vector3d axis = Eigen::Vector3d(0, 0, 1);
  const double alpha = 2.0, w0 = 0.3, tau = 0.012;  // rad/s², rad/s, s
  auto angle = [&](double t) { return w0 * t + 0.5 * alpha * t * t; };
  Predictor p(Prediction::kConstantRate);
  const double t = 0.5;
  p.observe({Eigen::Quaterniond(Eigen::AngleAxisd(angle(t), axis)),
             true,
             axis * (w0 + alpha * t),
             false,
             {},
             t});
  const Eigen::Quaterniond truth(Eigen::AngleAxisd(angle(t + tau), axis));
  EXPECT_NEAR(p.at(t + tau).q.angularDistance(truth), 0.5 * alpha * tau * tau, 1e-9);
}

TEST(RejectionGateTest, LimitsScaleWithTheUpdatesSinceTheLastAccepted) {
  RejectionGate g{2.0, 1.0};
  const TrackedPose a{Eigen::Quaterniond::Identity(), false, {}, true, Eigen::Vector3d::Zero(), 0};
  TrackedPose b = a;
  b.q = Eigen::Quaterniond(Eigen::AngleAxisd(3 * kDeg, Eigen::Vector3d::UnitX()));
  EXPECT_FALSE(g.accepts(a, b, 1));
  EXPECT_TRUE(g.accepts(a, b, 2));  // 3° over two updates: within 2° per update
  b.q = a.q;
  b.t_mm = Eigen::Vector3d(0, 0, 1.5);
  EXPECT_FALSE(g.accepts(a, b, 1));
  EXPECT_TRUE(RejectionGate{}.accepts(a, b, 1));  // off
  EXPECT_THROW((RejectionGate{-1, 0}.validate()), pmc::Error);
  EXPECT_THROW((RejectionGate{0, NAN}.validate()), pmc::Error);
}

// Identity poses at 300 Hz but for a 5° spike of the estimates inside one TR: with the gate the
// update that reads the spike is REJECTED, counted and G held; without it the spike is applied.
PacketProducer spiking_device(double spike_from_s, double spike_to_s) {
  auto k = std::make_shared<long>(-1500);
  return [=]() {
    const double t = double((*k)++) / 300.0;
    const bool spike = t >= spike_from_s && t < spike_to_s;
    const Eigen::Quaterniond q =
        spike ? Eigen::Quaterniond(Eigen::AngleAxisd(5 * kDeg, Eigen::Vector3d(0, 1, 0)))
              : Eigen::Quaterniond::Identity();
    firmware::PacketData d{};
    d.q_wxyz[0] = float(q.w()), d.q_wxyz[1] = float(q.x());
    d.q_wxyz[2] = float(q.y()), d.q_wxyz[3] = float(q.z());
    WirePacket w;
    w.q_wxyz = {d.q_wxyz[0], d.q_wxyz[1], d.q_wxyz[2], d.q_wxyz[3]};
    w.t_sample_s = t;
    w.n_bytes = firmware::encode_paper(d, w.bytes.data());
    w.t_sent_s = t + 0.9e-3 + 36 * 10 / 460800.0;
    return w;
  };
}

TEST(RejectionGateTest, APlantedJumpIsRejectedAndCountedAndAppliedWithoutTheGate) {
  auto run = [](bool gate) {
    VirtualTrackerSettings s;
    s.delay = QueryDelayModel::parametric(0.2, 0.0);
    s.tr_s = 7.5e-3;
    if (gate) s.gate.max_deg = 2.0;
    // The spike covers the packets one query reads: [0.1, 0.104) s.
    auto src = std::make_unique<VirtualTrackerSource>(spiking_device(0.1, 0.104), s);
    for (int tr = 0; tr < 40; ++tr) src->rotation({tr, tr * 7.5e-3, tr * 7.5e-3 + 3.76e-3});
    return src;
  };
  const auto with = run(true), without = run(false);
  int applied_without = 0, rejected_with = 0;
  double max_with = 0;
  for (size_t i = 0; i < with->records().size(); ++i) {
    const TrRecord& a = with->records()[i];
    const TrRecord& b = without->records()[i];
    rejected_with += a.rejected ? 1 : 0;
    max_with = std::max(max_with, a.g.angularDistance(Eigen::Quaterniond::Identity()) / kDeg);
    applied_without += b.g.angularDistance(Eigen::Quaterniond::Identity()) > 4 * kDeg ? 1 : 0;
    EXPECT_FALSE(b.rejected);
  }
  EXPECT_EQ(rejected_with, 1);
  EXPECT_EQ(with->rejected(), 1);
  EXPECT_LE(max_with, 1e-6);  // G held at the identity
  EXPECT_EQ(applied_without, 1);
}

// fig9-moderate through the virtual loop with the VectOrient device (the TR loop only): constant-
// rate prediction takes the fitted delay from ≈ 16.6 ms to within 2 ms of zero, and the lines
// acquired during motion are then no worse than the static ones (≤ 0.01° apart); the unpredicted
// error is the log's beside it.
TEST(Prediction, Fig9ModerateConstantRateRemovesTheLoopsDelay) {
  experiments::ScanSpec spec;
  spec.protocol = seqsim::preset_protocol("fig9");
  spec.motion = phantoms::make_scenario("fig9-moderate", spec.protocol.scan_duration_s(), 1);
  spec.physics = false;
  spec.seed = 1;
  const auto plain = experiments::run_tr_loop(spec);
  spec.tracker.predict = Prediction::kConstantRate;
  const auto predicted = experiments::run_tr_loop(spec);
  const ScanLogSummary &a = plain.summary, &b = predicted.summary;
  std::printf("fig9-moderate: none %s\nconstant-rate %s\n", a.line().c_str(), b.line().c_str());
  EXPECT_GT(a.delay_fit_ms, 10.0);
  EXPECT_LE(std::abs(b.delay_fit_ms), 2.0);
  EXPECT_LE(b.err_rms_deg_moving - b.err_rms_deg_static, 0.01);
  EXPECT_LT(b.err_rms_deg, a.err_rms_deg);
  EXPECT_NEAR(b.err_rms_deg_unpredicted, a.err_rms_deg, 1e-9);  // the same replies, unpredicted
}

}  // namespace
}  // namespace pmc::loop
