// Analytic path against an independent implementation (the phantom's primitives moved into the
// scanner frame and transformed there), and the production path (raster + NUFFT) against it.
#include <gtest/gtest.h>

#include <random>

#include "pmc/phantoms/phantom.hpp"
#include "pmc/seqsim/engine.hpp"
#include "test_util.hpp"

using namespace pmc;
using namespace pmc::seqsim;

namespace {

Protocol small_protocol() {
  Protocol p = preset_protocol("quick");
  p.name = "small";
  p.matrix = {32, 24, 8};
  p.voxel_mm = {6, 7, 16};  // FOV 192 × 168 × 128
  p.validate("test");
  return p;
}

Eigen::Quaterniond rot(double deg, Eigen::Vector3d axis) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(deg * M_PI / 180, axis.normalized()));
}

// The same object moved into the scanner frame: x_S = A(x_O − c) + c + d.
phantoms::Phantom moved(const phantoms::Phantom& p, const phantoms::Pose& pose,
                        const Eigen::Vector3d& c) {
  phantoms::Phantom q = p;
  const Eigen::Matrix3d A = pose.q_scanner_from_object.toRotationMatrix();
  for (auto& prim : q.primitives) {
    prim.centre_mm = A * (prim.centre_mm - c) + c + pose.d_mm;
    prim.R_object_from_local = A * prim.R_object_from_local;
  }
  return q;
}

// Plan with a different oblique pose and gradient rotation on every line.
ScanPlan moving_plan(const Protocol& p, const Eigen::Vector3d& centre, unsigned seed) {
  ScanPlan plan = plan_fixed(p, {}, Eigen::Matrix3d::Identity(), centre);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  for (auto& l : plan.lines) {
    l.pose.q_scanner_from_object = rot(30 + 15 * u(rng), {1 + 0.2 * u(rng), 0.7, -0.5});
    l.pose.d_mm = Eigen::Vector3d(3 * u(rng), -2 + u(rng), 4 * u(rng));
    l.G = rot(20 * u(rng), {u(rng), u(rng), 1}).toRotationMatrix();
  }
  return plan;
}

}  // namespace

TEST(AnalyticPath, EqualsTheTransformOfTheMovedPhantom) {
  const Protocol p = small_protocol();
  const Eigen::Vector3d pivot(7, -12, 25);
  const phantoms::Phantom ph = phantoms::make_phantom("ellipsoids");
  const ScanPlan plan = moving_plan(p, pivot, 11);
  const KSpace ks = simulate_analytic(plan, ph, 2);
  const std::vector<double> values = steady_state_values(ph, p);
  std::vector<std::complex<double>> ref;
  std::vector<std::complex<float>> got;
  for (int li = 0; li < p.n_lines(); li += 7) {
    const auto& l = plan.lines[size_t(li)];
    const phantoms::Phantom in_scanner = moved(ph, l.pose, pivot);
    for (int n = 0; n < p.n_readout(); ++n) {
      ref.push_back(in_scanner.fourier(l.G * p.k_logical(l.phase, l.partition, n), values));
      got.push_back(ks.line(li)[n]);
    }
  }
  const auto e = seqsim_test::rel_error(got, ref);
  std::printf("analytic path vs moved phantom: normwise %.2e, max %.2e\n", e.norm, e.max);
  EXPECT_LE(e.norm, 1e-4);
  EXPECT_LE(e.max, 1e-4);
}

TEST(ProductionPath, RasterAndNufftApproachTheAnalyticTransform) {
  const Protocol p = small_protocol();
  const Eigen::Vector3d pivot(7, -12, 25);
  const phantoms::Phantom ph = phantoms::make_phantom("ellipsoids");
  const ScanPlan plan = moving_plan(p, pivot, 5);
  const KSpace ref = simulate_analytic(plan, ph, 2);
  EngineOptions o;
  o.physics.effects = Effects::none();
  o.accuracy.max_spacing_mm = 1.0;
  double last = 1;
  for (int ss : {1, 2, 4}) {
    o.accuracy.supersample = ss;
    EngineStats st;
    const KSpace ks = simulate(plan, ph, phantoms::ScannerGeometry::defaults(1), o, &st);
    const auto e = seqsim_test::rel_error(ks.data, ref.data);
    std::printf(
        "raster supersample %d (fine %dx%dx%d, h %.2f/%.2f/%.2f mm): normwise %.2e, max %.2e\n", ss,
        st.fine_n[0], st.fine_n[1], st.fine_n[2], st.fine_spacing_mm.x(), st.fine_spacing_mm.y(),
        st.fine_spacing_mm.z(), e.norm, e.max);
    if (ss == 4) {
      EXPECT_LE(e.norm, 1e-3);
    }
    EXPECT_LT(e.norm, last);
    last = e.norm;
  }
}
