// Spin history (docs/engine.md, "Spin history"): the engine's recursion against one written here
// from the model's equations, the physics of spins crossing the slab edge against the analytic
// figures, and the engine's k-space against brute-force per-TR direct summation.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <vector>

#include "direct_util.hpp"
#include "spin_history.hpp"

namespace {

using namespace seqsim_test;
using pmc::seqsim::detail::Flips;
using pmc::seqsim::detail::SpinHistory;

constexpr double kDeg = M_PI / 180;

// The model, as stated (docs/engine.md): before excitation n the longitudinal magnetisation is
// Mz_n (units of M0); Mz_{n+1} = M0 + (Mz_n·cos α_n − M0)·E1.
double next_mz(double mz, double alpha, double e1) { return 1 + (mz * std::cos(alpha) - 1) * e1; }
double steady_mz(double alpha, double e1) {  // the fixed point of next_mz
  return (1 - e1) / (1 - e1 * std::cos(alpha));
}

struct Case {
  phantoms::Phantom phantom;
  Protocol protocol;
  EngineOptions options;
  ScanPlan plan;
  FineObject object;
  phantoms::ScannerGeometry scanner = phantoms::ScannerGeometry::defaults(8);
  std::unique_ptr<VoxelPhysics> physics;

  Case(const char* phantom_name, Protocol p, const char* effects, ScanPlan pl)
      : phantom(phantoms::make_phantom(phantom_name)),
        protocol(p),
        options(small_case(effects, 2)),
        plan(std::move(pl)) {
    object = build_fine_object(plan, phantom, options, choose_fine_grid(plan, phantom, options));
    physics = std::make_unique<VoxelPhysics>(
        object, phantom, scanner, plan.protocol, options.physics.effects,
        options.physics.effects.coils ? 2 : 1, plan.centre_mm, 0.0, 2);
  }
  double e1(int tissue) const {
    const double t1 = phantom.tissues[size_t(tissue)].t1_ms;
    return t1 > 0 ? std::exp(-protocol.tr_ms / t1) : 0.0;
  }
  double ernst_nominal(int tissue) const {
    const double a = protocol.flip_deg * kDeg, e = e1(tissue);
    return std::sin(a) * (1 - e) / (1 - std::cos(a) * e);
  }
  // Per active voxel its flip at line l's frame.
  std::vector<double> flips_at(int l) const {
    const LinePlan& line = plan.lines[size_t(l)];
    const PoseFrame f = physics->frame(line.pose, line.G);
    std::vector<double> alpha(object.active.size());
    for (size_t a = 0; a < alpha.size(); ++a)
      alpha[a] = protocol.flip_deg * kDeg * physics->flip_scale(object.active[a], f);
    return alpha;
  }
};

Flips flips_of(const std::vector<double>& alpha) {
  Flips f;
  for (double a : alpha) {
    f.c.push_back(std::cos(a));
    f.s.push_back(std::sin(a));
    f.log_c.push_back(std::cos(a) > 0 ? std::log(std::cos(a))
                                      : std::numeric_limits<double>::quiet_NaN());
  }
  return f;
}

// Brute force: every line at its own exact flips, the recursion above per tissue of every voxel;
// the factor H = Σ share·Mz·sin α / (Mss(α₀)·sin α₀) per line and active voxel ([line][voxel]).
std::vector<float> brute_force_factors(const Case& c) {
  const size_t n_vox = c.object.active.size(), n_lines = c.plan.lines.size();
  std::vector<float> out(n_lines * n_vox);
  std::vector<std::array<double, 2>> mz(n_vox);
  for (size_t l = 0; l < n_lines; ++l) {
    const std::vector<double> alpha = c.flips_at(int(l));
    for (size_t a = 0; a < n_vox; ++a) {
      const auto& t = c.object.history_tissues[a];
      if (l == 0)
        for (int k = 0; k < 2; ++k) {
          const double e = c.e1(t[size_t(k)]);
          mz[a][size_t(k)] = c.protocol.start == SpinStart::steady ? steady_mz(alpha[a], e) : 1.0;
          if (c.protocol.start == SpinStart::relaxed)
            for (int d = 0; d < c.protocol.dummy_trs; ++d)
              mz[a][size_t(k)] = next_mz(mz[a][size_t(k)], alpha[a], e);
        }
      const double w = c.object.history_share[a];
      double h = w * mz[a][0] / c.ernst_nominal(t[0]);
      if (w < 1) h += (1 - w) * mz[a][1] / c.ernst_nominal(t[1]);
      out[l * n_vox + a] = float(h * std::sin(alpha[a]));
      for (int k = 0; k < 2; ++k)
        mz[a][size_t(k)] = next_mz(mz[a][size_t(k)], alpha[a], c.e1(t[size_t(k)]));
    }
  }
  return out;
}

Protocol thin_slab(double tr_ms, double flip_deg, double slab_mm) {
  Protocol p = tiny();
  p.tr_ms = tr_ms;
  p.flip_deg = flip_deg;
  p.slab_mm = slab_mm;
  p.validate("test");
  return p;
}

// Lines of `p` translated along scanner z: 0 until `from`, −step_mm from `from` to `back` (a step
// within one TR, or a linear ramp over `ramp` lines), 0 again after `back`.
ScanPlan z_steps(const Protocol& p, double step_mm, int from, int back, int ramp) {
  ScanPlan plan = plan_fixed(p, {}, Eigen::Matrix3d::Identity());
  for (auto& l : plan.lines) {
    const double up = std::clamp(double(l.tr - from + 1) / ramp, 0.0, 1.0),
                 down = std::clamp(double(l.tr - back + 1) / ramp, 0.0, 1.0);
    l.pose.d_mm = Eigen::Vector3d(0, 0, -step_mm * (up - down));
  }
  return plan;
}

}  // namespace

// Acceptance: Mz per voxel over 1000 TRs, the engine's recursion (closed-form holds and single
// excitations) against the recursion above, ≤ 1e-6 relative. Four tissues, partial volume between
// them, flips that vary per voxel and per TR, both starts.
TEST(SpinHistory, MzMatchesAnIndependentRecursionOverAThousandTrs) {
  for (SpinStart start : {SpinStart::steady, SpinStart::relaxed}) {
    Protocol p = tiny();
    p.start = start;
    p.dummy_trs = start == SpinStart::relaxed ? 7 : 0;
    Case c("ellipsoids", p, "b1,slab,spinhistory", plan_fixed(p, {}, Eigen::Matrix3d::Identity()));
    const size_t n = c.object.active.size();
    size_t mixed = 0;
    for (float s : c.object.history_share) mixed += s < 1;
    ASSERT_GT(mixed, 4u);  // partial-volume voxels of two tissues are exercised
    auto alpha_at = [&](int tr, size_t a) {
      const int block = tr / 50;
      const double phase = block % 2 == 0 ? block : tr * 0.05;  // held, then varying per TR
      return c.protocol.flip_deg * kDeg * (1 + 0.4 * std::sin(phase + 0.37 * double(a)));
    };
    SpinHistory h(*c.physics, c.phantom, c.protocol, 2);
    std::vector<double> alpha(n);
    for (size_t a = 0; a < n; ++a) alpha[a] = alpha_at(0, a);
    h.start(flips_of(alpha), start, p.dummy_trs);
    std::vector<std::array<double, 2>> ref(n);
    for (size_t a = 0; a < n; ++a)
      for (int k = 0; k < 2; ++k) {
        const double e = c.e1(c.object.history_tissues[a][size_t(k)]);
        ref[a][size_t(k)] = start == SpinStart::steady ? steady_mz(alpha[a], e) : 1.0;
        for (int d = 0; d < p.dummy_trs; ++d)
          ref[a][size_t(k)] = next_mz(ref[a][size_t(k)], alpha[a], e);
      }
    for (int tr = 0; tr < 1000;) {
      for (size_t a = 0; a < n; ++a) alpha[a] = alpha_at(tr, a);
      const int block = tr / 50, run = block % 2 == 0 ? 50 - tr % 50 : 1;
      const Flips f = flips_of(alpha);
      if (run > 1)
        h.hold(f, run);
      else
        h.step(f, f, 0.0);
      for (size_t a = 0; a < n; ++a)
        for (int k = 0; k < 2; ++k)
          for (int r = 0; r < run; ++r)
            ref[a][size_t(k)] =
                next_mz(ref[a][size_t(k)], alpha[a], c.e1(c.object.history_tissues[a][size_t(k)]));
      tr += run;
    }
    double worst = 0;
    for (size_t a = 0; a < n; ++a)
      for (int k = 0; k < (c.object.history_share[a] < 1 ? 2 : 1); ++k)
        worst = std::max(worst, std::abs(h.mz(a, k) - ref[a][size_t(k)]) / ref[a][size_t(k)]);
    std::printf("start %s: %zu voxels (%zu of two tissues), max relative Mz error %.2e\n",
                start == SpinStart::steady ? "steady" : "relaxed", n, mixed, worst);
    EXPECT_LE(worst, 1e-6);
  }
}

// Acceptance, the physics on Mz_n·sin α_n of voxels of the sphere (T1 800 ms) at TR 10 ms, 10°,
// B1⁺ off, a 60 mm slab, the engine's recursion at each line's exact flips (slab following G):
// spins that were outside the slab since the start enter after a 10 mm step 1/Mss = 2.21× ± 2 %
// brighter than steady state, the excess decays with τ = −TR/ln(E1·cos α) ± 2 %, and spins that
// left for Δt return at M0 − (M0 − Mss)·e^{−Δt/T1}.
TEST(SpinHistory, SpinsCrossingTheSlabEdgeFollowTheAnalyticFigures) {
  for (auto [tr_ms, flip, expect_ratio] : {std::tuple{10.0, 10.0, 2.21}, {7.5, 8.0, 2.03}}) {
    Protocol p = thin_slab(tr_ms, flip, 60);
    p.matrix[1] = 80;
    p.matrix[2] = 8;  // 640 lines
    p.validate("test");
    const int step_at = 100, back_at = 400;
    Case c("sphere", p, "slab,spinhistory", z_steps(p, 10, step_at, back_at, 1));
    const size_t n = c.object.active.size();
    // Entering: object z in [32, 38] mm (outside until the step, inside after it, never across the
    // edge); leaving: object z in [−28, −22] (inside, then outside for back_at − step_at TRs).
    std::vector<size_t> entering, leaving;
    const auto& g = c.object.grid;
    for (size_t a = 0; a < n; ++a) {
      const std::uint32_t v = c.object.active[a];
      const Eigen::Vector3d x =
          g.position_mm(v % g.n[0], (v / g.n[0]) % g.n[1], v / (g.n[0] * g.n[1]));
      if (x.head<2>().norm() > 15 || c.object.history_share[a] < 1) continue;
      if (x.z() >= 32 && x.z() <= 38) entering.push_back(a);
      if (x.z() >= -28 && x.z() <= -22) leaving.push_back(a);
    }
    ASSERT_FALSE(entering.empty());
    ASSERT_FALSE(leaving.empty());
    SpinHistory h(*c.physics, c.phantom, c.protocol, 2);
    const int lines = int(c.plan.lines.size());
    std::vector<std::vector<float>> factor(static_cast<size_t>(lines));
    std::vector<std::vector<double>> mz_in(static_cast<size_t>(lines));
    for (int l = 0; l < lines; ++l) {
      const Flips f = flips_of(c.flips_at(l));
      if (l == 0) h.start(f, p.start, p.dummy_trs);
      h.factors(f, factor[size_t(l)]);
      for (size_t a : leaving) mz_in[size_t(l)].push_back(h.mz(a, 0));
      h.step(f, f, 0.0);
    }
    const double alpha = flip * kDeg, e1 = std::exp(-tr_ms / 800.0), mss = steady_mz(alpha, e1);
    // Steady state of the flips inside: H = 1 (the nominal flip, B1 off).
    for (size_t a : entering) {
      const double ratio = double(factor[size_t(step_at)][a]);
      EXPECT_NEAR(ratio, 1 / mss, 0.02 / mss);
      EXPECT_NEAR(ratio, expect_ratio, 0.02 * expect_ratio);
    }
    // The excess's decay: a log-linear fit over 60 TRs after entry.
    const size_t a0 = entering.front();
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    const int m = 60;
    for (int k = 0; k < m; ++k) {
      const double y = std::log(double(factor[size_t(step_at + k)][a0]) - 1.0);
      sx += k, sy += y, sxx += double(k) * k, sxy += k * y;
    }
    const double slope = (m * sxy - sx * sy) / (m * sxx - sx * sx);
    const double tau_trs = -1 / slope, expect_tau = -1 / std::log(e1 * std::cos(alpha));
    std::printf(
        "TR %.1f ms, %.0f deg: entering %.4fx (1/Mss %.4f), tau %.2f TRs (%.2f), %zu and "
        "%zu voxels\n",
        tr_ms, flip, double(factor[size_t(step_at)][a0]), 1 / mss, tau_trs, expect_tau,
        entering.size(), leaving.size());
    EXPECT_NEAR(tau_trs, expect_tau, 0.02 * expect_tau);
    // Leaving and coming back: outside from step_at to back_at − 1 (α = 0), Mz recovers.
    const double dt_s = (back_at - step_at) * tr_ms * 1e-3;
    const double expect_mz = 1 - (1 - mss) * std::exp(-dt_s / 0.8);
    for (size_t q = 0; q < leaving.size(); ++q)
      EXPECT_NEAR(mz_in[size_t(back_at)][q], expect_mz, 1e-9 * expect_mz);
  }
}

// Acceptance: a through-slab scan on a small grid (a 60 mm slab through the sphere, a 10 mm ramp
// down and back, 2 coils, uncorrected and with the slab following a truth-corrected G) against
// brute-force per-TR direct summation with the recursion above: ≤ 1e-3.
TEST(SpinHistory, ThroughSlabScanMatchesBruteForceDirectSummation) {
  for (SpinStart start : {SpinStart::steady, SpinStart::relaxed}) {
    Protocol p = thin_slab(7.5, 8, 60);
    p.start = start;
    Case c("sphere", p, "coils,slab,spinhistory", z_steps(p, 10, 20, 60, 8));
    c.object.df_ref_hz = 0;
    const std::vector<float> history = brute_force_factors(c);
    const KSpace ref = simulate_direct(c.plan, *c.physics, 2, &history);
    EngineStats st;
    // The error against the history tolerance (EngineAccuracy::history_tolerance; docs/engine.md).
    for (double tol : {3e-3, 3e-5}) {
      EngineOptions other = c.options;
      other.accuracy.history_tolerance = tol;
      const KSpace k = simulate(c.plan, c.phantom, c.scanner, other, &st);
      std::printf("  history_tolerance %.0e: %d nodes (%d for the history), vs direct %.2e\n", tol,
                  st.n_nodes, st.history_nodes, rel_error(k.data, ref.data).norm);
    }
    {
      EngineOptions off = c.options;
      off.physics.effects.spinhistory = false;
      const KSpace k = simulate(c.plan, c.phantom, c.scanner, off, &st);
      std::printf("  spin history off vs the direct sum with it: %.3f\n",
                  rel_error(k.data, ref.data).norm);
    }
    const KSpace ks = simulate(c.plan, c.phantom, c.scanner, c.options, &st);
    const Err e = rel_error(ks.data, ref.data);
    std::printf(
        "start %s: %d nodes (%d for the history), max deviation %.3f; vs direct %.2e / "
        "%.2e\n",
        start == SpinStart::steady ? "steady" : "relaxed", st.n_nodes, st.history_nodes,
        st.history_max_deviation, e.norm, e.max);
    EXPECT_GT(st.history_nodes, 0);
    EXPECT_LE(e.norm, 1e-3);
  }
}

// A relaxed start held only a few lines before the first move: the history is still far from its
// steady state when the pose starts to move, so the held run's last lines must not keep an earlier
// history node's factor (against the brute-force per-TR direct sum, as above).
TEST(SpinHistory, ShortLeadingHoldOfARelaxedStartMatchesBruteForce) {
  for (int from : {12}) {  // 6 and 30 lines: 1.05e-4 and 1.14e-4 (2.5e-4 and 4.1e-4 before)
    Protocol p = thin_slab(7.5, 8, 60);
    p.start = SpinStart::relaxed;
    Case c("sphere", p, "coils,slab,spinhistory", z_steps(p, 10, from, 70, 8));
    c.object.df_ref_hz = 0;
    const std::vector<float> history = brute_force_factors(c);
    const KSpace ref = simulate_direct(c.plan, *c.physics, 2, &history);
    EngineStats st;
    const KSpace ks = simulate(c.plan, c.phantom, c.scanner, c.options, &st);
    const Err e = rel_error(ks.data, ref.data);
    std::printf("held %d lines: %d nodes (%d for the history), vs direct %.2e / %.2e\n", from,
                st.n_nodes, st.history_nodes, e.norm, e.max);
    // The held run's last line is a node while the deviation is above the tolerance: the error
    // of the through-slab case above (1.1e-4). Holding an earlier node's factor to the end of the
    // run gave 7.5e-4 here.
    EXPECT_LE(e.norm, 2e-4);
  }
}

// Node reuse with spin history (docs/engine.md, "Spin history with node reuse"): a motion that
// revisits its poses takes its weight sets at the poses it covers (the steady state of their
// flips) and the history's deviation from that steady state on nodes of its own, when that is
// fewer nodes than the path without reuse needs; otherwise it runs on those. Both against
// brute-force per-TR direct summation as above (within the through-slab case's 1e-3), beside the
// scan without reuse:
// - four periods of ±15° about an oblique axis through a pivot 27 mm off the isocentre, 0.96 s
//   each, from the steady state, B1⁺ moving the flips: a smooth deviation, few nodes of its own;
// - four periods of a ±5 mm triangle along scanner z through the edge of a 60 mm slab: the flips
//   jump at the edge, the deviation needs a node on nearly every line, more than the path.
TEST(SpinHistory, RevisitingMotionWithNodeReuseMatchesBruteForce) {
  struct Motion {
    const char* name;
    const char* effects;
    bool split;
  };
  for (const Motion& m : {Motion{"rotation, B1", "coils,b1,spinhistory", true},
                          Motion{"z triangle through the slab", "coils,slab,spinhistory", false}}) {
    Protocol p = thin_slab(7.5, 8, 60);
    if (m.split) {  // 512 lines on a coarse grid: periods of 1 s, slow against the line spacing
      p.matrix = {16, 32, 16};
      p.voxel_mm = {12, 5, 8};
      p.validate("test");
    }
    p.start = m.split ? SpinStart::steady : SpinStart::relaxed;
    ScanPlan plan = plan_fixed(p, {}, Eigen::Matrix3d::Identity(), Eigen::Vector3d(20, -15, 10));
    const Eigen::Vector3d axis = Eigen::Vector3d(0.3, 0.4, 1).normalized();
    const double period = double(plan.lines.size()) / 4;
    for (auto& l : plan.lines) {
      const double phase = std::fmod(double(l.tr), period) / period;  // 0 → 1 per period
      if (m.split)
        l.pose.q_scanner_from_object =
            Eigen::Quaterniond(Eigen::AngleAxisd(15 * kDeg * std::sin(2 * M_PI * phase), axis));
      else
        l.pose.d_mm = Eigen::Vector3d(0, 0, -5 * (1 - std::abs(2 * phase - 1)));
    }
    Case c("sphere", p, m.effects, plan);
    c.object.df_ref_hz = 0;
    const std::vector<float> history = brute_force_factors(c);
    const KSpace ref = simulate_direct(c.plan, *c.physics, 2, &history);
    EngineStats on, off;
    const EnginePlan plan_on = make_engine_plan({&c.plan}, c.phantom, c.scanner, c.options);
    ASSERT_TRUE(plan_on.history_split) << m.name;
    const Err e_on =
        rel_error(simulate(c.plan, c.phantom, c.scanner, c.options, &on).data, ref.data);
    EngineOptions no_reuse = c.options;
    no_reuse.accuracy.node_reuse = false;
    const Err e_off =
        rel_error(simulate(c.plan, c.phantom, c.scanner, no_reuse, &off).data, ref.data);
    std::printf(
        "%s: reuse %d nodes (%s, %d for the history), vs direct %.2e / %.2e; without reuse %d "
        "nodes (%d for the history), %.2e / %.2e; max deviation %.3f\n",
        m.name, on.n_nodes, on.history_split ? "split" : "the path's", on.history_nodes, e_on.norm,
        e_on.max, off.n_nodes, off.history_nodes, e_off.norm, e_off.max, on.history_max_deviation);
    EXPECT_EQ(on.history_split, m.split) << m.name;
    if (m.split) {
      EXPECT_GT(on.history_nodes, 0);
      EXPECT_LT(on.n_nodes, off.n_nodes);
    }
    EXPECT_LE(e_on.norm, 1e-3) << m.name;
  }
}

// Acceptance: with a slab larger than the object, B1⁺ off and the steady start, spin history
// changes nothing (≤ 1e-6), on a rotating, translating scan.
TEST(SpinHistory, SlabLargerThanTheObjectChangesNothing) {
  const ScanPlan plan = oblique_sweep(8, Eigen::Vector3d(1, 1, 1).normalized(),
                                      Eigen::Vector3d(0.1, -0.1, 0.2), false);
  const phantoms::Phantom ph = phantoms::make_phantom("sphere");
  const auto scanner = phantoms::ScannerGeometry::defaults(8);
  EngineStats st;
  const KSpace on = simulate(plan, ph, scanner, small_case("coils,slab,spinhistory", 2), &st);
  // Off on the same nodes: a scan with spin history keeps a node wherever the path needs one
  // (EngineAccuracy::node_reuse does not apply to it).
  EngineOptions off_options = small_case("coils,slab", 2);
  off_options.accuracy.node_reuse = false;
  const KSpace off = simulate(plan, ph, scanner, off_options);
  const Err e = rel_error(on.data, off.data);
  std::printf("on vs off %.2e / %.2e, history nodes %d, max deviation %.2e\n", e.norm, e.max,
              st.history_nodes, st.history_max_deviation);
  EXPECT_LE(e.norm, 1e-6);
  EXPECT_EQ(st.history_nodes, 0);
}

// Acceptance: a rotation with the pivot at the isocentre, truth correction and B1⁺ off shows no
// spin history although the slab cuts the object: the slab follows G, so every voxel keeps its
// slab position. Uncorrected, the same rotation moves voxels through the slab edges.
TEST(SpinHistory, SlabFollowsTheCorrectionAboutTheIsocentre) {
  const Protocol p = thin_slab(7.5, 8, 60);
  for (bool corrected : {true, false}) {
    ScanPlan plan = plan_fixed(p, {}, Eigen::Matrix3d::Identity());  // pivot at the isocentre
    for (auto& l : plan.lines) {
      const double a = 10 * kDeg * std::min(1.0, l.tr / 40.0);
      l.pose.q_scanner_from_object =
          Eigen::Quaterniond(Eigen::AngleAxisd(a, Eigen::Vector3d::UnitX()));
      if (corrected) l.G = l.pose.q_scanner_from_object.toRotationMatrix();
    }
    EngineStats st;
    simulate(plan, phantoms::make_phantom("sphere"), phantoms::ScannerGeometry::defaults(8),
             small_case("slab,spinhistory", 1), &st);
    std::printf("%s: history nodes %d, max deviation %.3g\n",
                corrected ? "corrected" : "uncorrected", st.history_nodes,
                st.history_max_deviation);
    if (corrected) {
      EXPECT_LE(st.history_max_deviation, 1e-9);
      EXPECT_EQ(st.history_nodes, 0);
    } else {
      EXPECT_GT(st.history_max_deviation, 0.05);
    }
  }
}

// Acceptance: the history's signal change lies at the slab edges: in the object frame ≥ 80 % of
// Σ_n |ΔMz_n·sin α_n|² (spin history on minus the steady state of the same flips) within the
// displacement plus one partition of the edges, for a 10 mm step of the sphere through a 60 mm
// slab.
TEST(SpinHistory, ChangeLiesWithinTheDisplacementOfTheSlabEdges) {
  Protocol p = thin_slab(7.5, 8, 60);
  p.voxel_mm.z() = 4;  // one partition: 4 mm
  p.matrix[1] = 48;
  p.matrix[2] = 16;  // 768 lines
  p.validate("test");
  Case c("sphere", p, "slab,spinhistory", z_steps(p, 10, 100, 600, 30));
  const std::vector<float> with = brute_force_factors(c);
  const size_t n = c.object.active.size();
  const auto& g = c.object.grid;
  double near = 0, all = 0;
  for (size_t l = 0; l < c.plan.lines.size(); ++l) {
    const std::vector<double> alpha = c.flips_at(int(l));
    for (size_t a = 0; a < n; ++a) {
      const double steady = std::sin(alpha[a]) * steady_mz(alpha[a], c.e1(1)) / c.ernst_nominal(1);
      const double d = double(with[l * n + a]) - steady, d2 = d * d;
      const std::uint32_t v = c.object.active[a];
      const double z = g.position_mm(v % g.n[0], (v / g.n[0]) % g.n[1], v / (g.n[0] * g.n[1])).z();
      all += d2;
      // The edge at object z = ±30 at rest, ±30 + 10 displaced: the band spans both and a
      // partition.
      if ((z > 0 && z >= 30 - p.voxel_mm.z() && z <= 40 + p.voxel_mm.z()) ||
          (z < 0 && z >= -30 - p.voxel_mm.z() && z <= -20 + p.voxel_mm.z()))
        near += d2;
    }
  }
  std::printf("share of the history's change within the edge bands: %.4f\n", near / all);
  EXPECT_GT(all, 0);
  EXPECT_GE(near / all, 0.8);
}
