// Slab profile, B1+ and the spoiled-GRE steady state against expectations written here from the
// models' documented definitions (docs/references.md, "Slab, B1+ and the Ernst steady state"):
//   - the steady state by a TR-by-TR recursion of the longitudinal magnetisation (ideal spoiling);
//     the closed-form Ernst expression only in the k = 0 test's quadrature over a ball;
//   - B1+ from docs/phantoms.md ("Scanner geometry"): 1 − 0.1·(r/75 mm)² + 2e-4·y/mm, r = |x_S|,
//     plus b1_gradient_per_mm·z; ScannerGeometry::b1_scale is never called here;
//   - the slab as the exact fraction of the voxel (a box of the fine grid's spacing, rotated with
//     the object) inside |z_S| ≤ slab/2, from the distribution of a sum of uniform variables.
// The calls under test: VoxelPhysics::terms (the per-voxel amplitude the NUFFT transforms),
// steady_state_signal, the fine object's raster of a uniform sphere, and simulate's k-space centre.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "pmc/phantoms/phantom.hpp"
#include "pmc/phantoms/scanner.hpp"
#include "pmc/seqsim/engine.hpp"
#include "pmc/seqsim/fine_object.hpp"

using namespace pmc;
using namespace pmc::seqsim;

namespace {

constexpr double kDeg = M_PI / 180;

// Spoiled-GRE steady state per unit M0 by the TR-by-TR recursion, starting from equilibrium:
// just before pulse n the longitudinal magnetisation is Mz; the pulse leaves Mz·cos α (the
// transverse part, Mz·sin α, is the echo's signal and is spoiled before the next pulse); T1
// recovery over TR gives Mz' = M0 + (Mz·cos α − M0)·E1.
struct Recursion {
  double signal = 0;    // Mz·sin α before the last pulse
  long trs = 0;         // TRs run
  double residual = 0;  // bound on |Mz − Mz(∞)| left: |last change|·q/(1 − q), q = |E1 cos α|
};

Recursion spoiled_gre_recursion(double flip_rad, double tr_ms, double t1_ms, double tol = 1e-14) {
  const double e1 = std::exp(-tr_ms / t1_ms), q = std::abs(e1 * std::cos(flip_rad));
  // The deviation from the steady state, at most M0 at the start, shrinks by q per TR:
  // ln(tol)/ln(q) TRs (at least 20) leave less than tol·M0.
  const long n = std::max(20L, long(std::ceil(std::log(tol) / std::log(std::max(q, 1e-300)))));
  double mz = 1.0, last = 0;
  for (long i = 0; i < n; ++i) {
    const double next = 1.0 + (mz * std::cos(flip_rad) - 1.0) * e1;
    last = next - mz;
    mz = next;
  }
  return {mz * std::sin(flip_rad), n, q < 1 ? std::abs(last) * q / (1 - q) : 1.0};
}

// B1+ of the documented scanner model (docs/phantoms.md), written from its description.
double documented_b1(const Eigen::Vector3d& x_mm, double gradient_per_mm) {
  const double r = x_mm.norm();
  return 1.0 - 0.1 * (r / 75.0) * (r / 75.0) + 2e-4 * x_mm.y() + gradient_per_mm * x_mm.z();
}

// P(S ≤ t) for S = Σ V_i, V_i uniform on [0, w_i] (widths > 0): inclusion–exclusion over the
// corners, F(t) = Σ_ε (−1)^|ε| (t − ε·w)₊ⁿ / (n!·Π w_i).
double sum_of_uniforms_cdf(double t, const std::vector<double>& w) {
  double total = 0;
  for (double v : w) total += v;
  if (t <= 0) return 0;
  if (t >= total) return 1;
  const int n = int(w.size());
  double prod = 1, fact = 1;
  for (int i = 0; i < n; ++i) {
    prod *= w[size_t(i)];
    fact *= i + 1;
  }
  double s = 0;
  for (int m = 0; m < (1 << n); ++m) {
    double shift = 0;
    int bits = 0;
    for (int i = 0; i < n; ++i)
      if (m & (1 << i)) {
        shift += w[size_t(i)];
        ++bits;
      }
    const double u = t - shift;
    if (u > 0) s += (bits % 2 ? -1.0 : 1.0) * std::pow(u, n);
  }
  return s / (fact * prod);
}

// Fraction of the box centred at scanner z = zc, with edges h_a along the columns a_a of A (the
// object's axes in the scanner frame), that lies inside the slab |z| ≤ slab/2. A point of the box
// has z = zc + Σ_a A(2,a)·u_a, u_a uniform on [−h_a/2, h_a/2]: z − zc + W/2 is a sum of uniforms
// on [0, |A(2,a)|·h_a], W their total.
double exact_slab_fraction(double zc, const Eigen::Matrix3d& A, const Eigen::Vector3d& h,
                           double slab_mm) {
  std::vector<double> w;
  double total = 0;
  for (int a = 0; a < 3; ++a) {
    const double wa = std::abs(A(2, a)) * h[a];
    if (wa > 1e-9) w.push_back(wa);  // a face parallel to the slab: no spread along z
    total += wa;
  }
  if (w.empty()) return std::abs(zc) <= 0.5 * slab_mm ? 1.0 : 0.0;
  const double base = zc - 0.5 * total;  // the lowest z of the box
  return sum_of_uniforms_cdf(0.5 * slab_mm - base, w) -
         sum_of_uniforms_cdf(-0.5 * slab_mm - base, w);
}

// One voxel of a hand-built fine object (m0 = 1) placed so that its centre sits at scanner
// position x_s for pose (q, d) about centre c: x_O = Aᵀ(x_S − c − d) + c (docs/CONVENTIONS.md).
struct OneVoxel {
  FineObject obj;
  OneVoxel(const Eigen::Vector3d& x_s, const Eigen::Matrix3d& A, const Eigen::Vector3d& c,
           const Eigen::Vector3d& d, const Eigen::Vector3d& h, std::uint16_t label) {
    obj.grid.n = {1, 1, 1};
    obj.grid.spacing_mm = h;
    obj.grid.origin_mm = A.transpose() * (x_s - c - d) + c;
    obj.m0 = {1.0f};
    obj.label = {label};
    obj.active = {0};
  }
};

struct PoseCase {
  const char* name;
  Eigen::Matrix3d A;
  Eigen::Vector3d c, d;
};

// The call under test: the engine's terms of one voxel of tissue `label` at scanner position
// x_s (mm), the object at pose pc (x_s = A·(x_o − c) + c + d, A scanner-from-object).
VoxelTerms engine_terms(const Eigen::Vector3d& x_s, const PoseCase& pc, const Eigen::Vector3d& h,
                        std::uint16_t label, const phantoms::Phantom& ph,
                        const phantoms::ScannerGeometry& scanner, const Protocol& p,
                        const Effects& fx) {
  OneVoxel one(x_s, pc.A, pc.c, pc.d, h, label);
  VoxelPhysics phys(one.obj, ph, scanner, p, fx, 1, pc.c);
  phantoms::Pose pose;
  pose.q_scanner_from_object = Eigen::Quaterniond(pc.A);
  pose.d_mm = pc.d;
  VoxelTerms out;
  phys.terms(0, phys.frame(pose), 0, 1, out);
  return out;
}

std::vector<PoseCase> pose_cases() {
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(30 * kDeg, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  return {
      {"identity", Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()},
      {"30 deg about (1,2,3), pivot (0,-3,4), d (1.5,-2,3)", R, Eigen::Vector3d(0, -3, 4),
       Eigen::Vector3d(1.5, -2, 3)}};
}

// Scanner positions: a lattice over and beyond the object (B1+ from 0.6 to its maximum), fine
// sweeps across both slab edges, and far off-centre points at the B1+ extremes.
std::vector<Eigen::Vector3d> test_positions(double slab_mm) {
  std::vector<Eigen::Vector3d> x;
  const double e = 0.5 * slab_mm;
  for (double px : {-150.0, -110.0, -75.0, -40.0, 0.0, 40.0, 75.0, 110.0, 150.0})
    for (double py : {-80.0, -40.0, 0.0, 5.6, 40.0, 80.0})
      for (double pz : {-80.0, -e - 0.9, -e - 0.4, -e, -e + 0.3, -e + 0.8, -30.0, 0.0, 30.0,
                        e - 0.7, e, e + 0.5, e + 1.2, 80.0})
        x.emplace_back(px, py, pz);
  for (const Eigen::Vector3d& at :
       {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(70, -45, 0), Eigen::Vector3d(-107, 20, 0)})
    for (double s : {-1.0, 1.0})
      for (int i = -60; i <= 60; ++i) x.push_back(at + Eigen::Vector3d(0, 0, s * (e + 0.025 * i)));
  x.emplace_back(0, 5.6, 0);     // the B1+ maximum of the documented model
  x.emplace_back(0, -170, 0);    // the lowest B1+ probed (0.45)
  x.emplace_back(120, 120, 20);  // 0.48
  return x;
}

TEST(FlipReference, SlabAndB1AmplitudePerPositionAgainstDocumentedModel) {
  const phantoms::Phantom ph = phantoms::make_phantom("pineapple");
  const Protocol p = preset_protocol("fig9");  // TR 7.5 ms, 8°, slab 128 mm
  const Eigen::Vector3d h(0.64, 0.64, 2.0);    // the fig9 fine grid's spacing (docs/engine.md)
  Effects fx = Effects::none();
  fx.b1 = fx.slab = true;
  const std::vector<Eigen::Vector3d> xs = test_positions(p.slab_mm);
  // The default scanner, and one with the documented extra linear B1+ term along z.
  for (double gradient : {0.0, 1.5e-3}) {
    phantoms::ScannerGeometry scanner = phantoms::ScannerGeometry::defaults(1);
    scanner.b1_gradient_per_mm = gradient;
    for (const PoseCase& pc : pose_cases()) {
      double worst_far = 0, worst_edge = 0, worst_ramp = 0, b1_lo = 1e9, b1_hi = -1e9;
      int n_far = 0, n_edge = 0, n_partial = 0;
      // Half the voxel's extent along scanner z: positions closer than that to an edge are
      // "edge" positions, the rest are fully inside or fully outside.
      const double half_extent = 0.5 * (std::abs(pc.A(2, 0)) * h[0] + std::abs(pc.A(2, 1)) * h[1] +
                                        std::abs(pc.A(2, 2)) * h[2]);
      for (std::uint16_t label : {std::uint16_t(1), std::uint16_t(2), std::uint16_t(3),
                                  std::uint16_t(4), std::uint16_t(5)}) {
        const phantoms::Tissue& t = ph.tissues[label];
        const double nominal = spoiled_gre_recursion(p.flip_deg * kDeg, p.tr_ms, t.t1_ms).signal;
        for (const Eigen::Vector3d& x_s : xs) {
          const VoxelTerms out = engine_terms(x_s, pc, h, label, ph, scanner, p, fx);
          const double b1 = documented_b1(x_s, gradient);
          const double ratio =
              spoiled_gre_recursion(p.flip_deg * kDeg * b1, p.tr_ms, t.t1_ms).signal / nominal;
          const double frac = exact_slab_fraction(x_s.z(), pc.A, h, p.slab_mm);
          const double expected = ratio * frac;
          const double err = std::abs(double(out.amp) - expected);
          const bool edge = std::abs(std::abs(x_s.z()) - 0.5 * p.slab_mm) < half_extent;
          if (edge) {
            // Diagnostic only: the fraction spread linearly over the voxel's projected extent.
            const double ramp = std::clamp(
                (0.5 * p.slab_mm - std::abs(x_s.z())) / (2 * half_extent) + 0.5, 0.0, 1.0);
            worst_ramp = std::max(worst_ramp, std::abs(double(out.amp) - ratio * ramp));
            worst_edge = std::max(worst_edge, err);
            ++n_edge;
            if (frac > 1e-6 && frac < 1 - 1e-6) ++n_partial;
          } else {
            worst_far = std::max(worst_far, err);
            ++n_far;
          }
          if (frac > 0) {
            b1_lo = std::min(b1_lo, b1);
            b1_hi = std::max(b1_hi, b1);
          }
        }
      }
      std::printf(
          "slab x B1+ (%s, b1_gradient_per_mm %.1e): B1+ %.3f..%.4f over %d inside/outside "
          "positions, max |amp - expected| %.2e (bound 7e-8); %d within the voxel's half "
          "extent (%.3f mm) of an edge (%d partial), max %.2e\n",
          pc.name, gradient, b1_lo, b1_hi, n_far, worst_far, n_edge, half_extent, n_partial,
          worst_edge);
      // The amplitude is a float: rounding to it costs up to half an ulp, 6e-8 for values in
      // [1, 2) (B1+ reaches 1.03 here); the bound adds the double arithmetic's 1e-14.
      EXPECT_LE(worst_far, 7e-8);
      EXPECT_GT(n_partial, 100);
      if (pc.A.isIdentity()) {
        // An axis-aligned box: its fraction inside is linear across the edge, exact in the engine.
        std::printf("  identity edge: max %.2e (bound 7e-8)\n", worst_edge);
        EXPECT_LE(worst_edge, 7e-8);  // the same rounding bound as above
      } else {
        std::printf(
            "  rotated edge: max %.2e (bound 8e-2); against a linear ramp over the "
            "projected extent (diagnostic) %.2e\n",
            worst_edge, worst_ramp);
        // The engine spreads a rotated voxel's fraction linearly over its projected extent
        // (fine_object.cpp), the diagnostic's figure; the exact fraction of a rotated box is a
        // piecewise cubic with the same mean. Their difference, 5.7e-2 at most at this pose, is
        // that approximation (docs/references.md), not rounding.
        EXPECT_LE(worst_edge, 8e-2);
      }
    }
  }
}

// Across an edge the two profiles, the engine's ramp and the exact fraction, carry the same total
// (both are distributions of zero mean about the edge), so the slab's effective thickness is exact
// at every pose: ∫ (amp − fraction) dz over the edge vanishes.
TEST(FlipReference, SlabEdgeIntegralMatchesTheExactFractionAtEveryPose) {
  const phantoms::Phantom ph = phantoms::make_phantom("pineapple");
  const Protocol p = preset_protocol("fig9");
  const Eigen::Vector3d h(0.64, 0.64, 2.0);
  Effects fx = Effects::none();
  fx.slab = true;
  const phantoms::ScannerGeometry scanner = phantoms::ScannerGeometry::defaults(1);
  for (const PoseCase& pc : pose_cases()) {
    const double dz = 0.005, e = 0.5 * p.slab_mm;
    double engine = 0, exact = 0;
    for (int i = 0; i < int(std::lround(6 / dz)); ++i) {
      const double z = e - 3 + (i + 0.5) * dz;  // midpoints of [e − 3, e + 3]
      const Eigen::Vector3d x_s(20, -10, z);
      const VoxelTerms out = engine_terms(x_s, pc, h, 2, ph, scanner, p, fx);
      engine += double(out.amp) * dz;
      exact += exact_slab_fraction(z, pc.A, h, p.slab_mm) * dz;
    }
    // Over [e − 3, e + 3] mm both integrals are 3 mm (the part inside the slab).
    std::printf(
        "slab edge integral (%s): engine %.9f mm, exact %.9f mm, |diff| %.2e mm (bound "
        "2e-7 mm)\n",
        pc.name, engine, exact, std::abs(engine - exact));
    // The bound is the worst case of the float amplitudes' rounding (1200 steps of 5 µm, each
    // off by at most 3e-8), 200× the measured 1e-9 mm: rounding, not a tolerance for the model.
    // The midpoint rule integrates the piecewise-polynomial profiles to well below that.
    EXPECT_LE(std::abs(engine - exact), 2e-7);
    EXPECT_NEAR(exact, 3.0, 1e-9);
  }
}

// Through the whole engine: the k-space centre of a uniform sphere (radius 50 mm) moved off-centre
// into the low-B1+ region is Σ_v amp_v·h³ (at k = 0 the phase, the voxel filter and the NUFFT's
// kernel sum are exact), so its ratio with B1+ on and off is the object's mean flip factor. The
// expectation integrates the documented B1+ over the ball (midpoint rule in r, cos θ, φ) with the
// steady state written here.
TEST(FlipReference, OffCentreSphereKSpaceCentreAgainstIntegratedB1) {
  const phantoms::Phantom ph = phantoms::make_phantom("sphere");
  const double radius = 50, t1 = ph.tissues[1].t1_ms;
  Protocol p = preset_protocol("quick");
  p.matrix = {24, 16, 8};
  p.voxel_mm = {12, 15, 32};  // FOV 288 × 240 × 256 mm: the moved sphere stays inside
  p.slab_mm = 256;
  p.flip_deg = 30;  // well above the Ernst angle (8°): the signal follows B1+ (at 8° it is flat)
  p.validate("test");
  phantoms::Pose pose;
  pose.d_mm = Eigen::Vector3d(60, -45, 20);  // B1+ from 0.70 to 0.98 over the sphere
  const ScanPlan plan = plan_fixed(p, pose, Eigen::Matrix3d::Identity());
  const auto scanner = phantoms::ScannerGeometry::defaults(1);
  EngineOptions o;
  o.accuracy.max_spacing_mm = 3;
  o.physics.effects = Effects::none();
  const KSpace off = simulate(plan, ph, scanner, o);
  o.physics.effects.b1 = true;
  const KSpace on = simulate(plan, ph, scanner, o);
  const int centre_line = p.tr_of(p.matrix[1] / 2, p.matrix[2] / 2);
  const std::complex<float> dc_off = off.line(centre_line)[p.centre_sample()],
                            dc_on = on.line(centre_line)[p.centre_sample()];
  const double engine = std::abs(std::complex<double>(dc_on) / std::complex<double>(dc_off));

  auto ernst = [&](double flip) {
    const double e1 = std::exp(-p.tr_ms / t1);
    return std::sin(flip) * (1 - e1) / (1 - std::cos(flip) * e1);
  };
  const int nr = 100, nt = 100, nf = 64;
  double num = 0, den = 0, b1_lo = 1e9, b1_hi = -1e9;
  for (int ir = 0; ir < nr; ++ir) {
    const double r = radius * (ir + 0.5) / nr;
    for (int it = 0; it < nt; ++it) {
      const double ct = -1 + 2 * (it + 0.5) / nt, st = std::sqrt(1 - ct * ct);
      for (int iff = 0; iff < nf; ++iff) {
        const double phi = 2 * M_PI * (iff + 0.5) / nf;
        const Eigen::Vector3d x =
            pose.d_mm + r * Eigen::Vector3d(st * std::cos(phi), st * std::sin(phi), ct);
        const double b1 = documented_b1(x, 0.0);
        b1_lo = std::min(b1_lo, b1);
        b1_hi = std::max(b1_hi, b1);
        num += r * r * ernst(p.flip_deg * kDeg * b1);
        den += r * r;
      }
    }
  }
  const double expected = num / den / ernst(p.flip_deg * kDeg);
  std::printf(
      "off-centre sphere, flip 30 deg, B1+ %.3f..%.3f: k-space centre ratio b1 on/off "
      "%.6f, integrated %.6f, relative %.1e (bound 5e-3)\n",
      b1_lo, b1_hi, engine, expected, std::abs(engine / expected - 1));
  // Not rounding: the engine scales a voxel's flip by its centre sample's tissue, so the surface
  // voxels whose centre lies in air keep their partial-volume signal at the nominal flip
  // (fine_object.cpp). That is first order in the fine spacing: 3.0e-3 at 3 mm, 2.3e-3 at 2 mm,
  // 1.5e-3 at 1.5 mm, whatever the supersampling (docs/references.md). A B1+ error of a factor 2
  // in its variation moves the ratio by far more.
  EXPECT_NEAR(engine / expected, 1.0, 5e-3);
}

struct ErnstCase {
  double t1_ms, tr_ms, te_ms, flip_deg;
};

// The paper protocols' tissues (steady_state_signal, what the raster paints per tissue) at the
// presets, and at B1+ scales from the documented model's range.
TEST(FlipReference, SteadyStateSignalOfThePresetsAgainstTrByTrRecursion) {
  const phantoms::Phantom ph = phantoms::make_phantom("pineapple");
  double worst = 0, worst_residual = 0;
  long max_trs = 0;
  int n = 0;
  for (const std::string& name : preset_names()) {
    const Protocol p = preset_protocol(name);
    for (const phantoms::Tissue& t : ph.tissues) {
      if (t.pd == 0) continue;
      for (double b1 : {1.0, 0.6, 0.8, 1.0006, 1.2}) {
        const Recursion r = spoiled_gre_recursion(p.flip_deg * kDeg * b1, p.tr_ms, t.t1_ms);
        const double expected = t.pd * r.signal * std::exp(-p.te_ms / t.t2star_ms);
        const double got = steady_state_signal(t, p, b1);
        worst = std::max(worst, std::abs(got - expected) / expected);
        worst_residual =
            std::max(worst_residual, r.residual / (r.signal / std::sin(p.flip_deg * kDeg * b1)));
        max_trs = std::max(max_trs, r.trs);
        ++n;
      }
    }
  }
  std::printf(
      "steady_state_signal, %d tissue x preset x B1+ cases: max relative error %.2e "
      "(bound 1e-12); recursion up to %ld TRs, residual <= %.1e of Mz\n",
      n, worst, max_trs, worst_residual);
  // The bound is 50× the measured 1.8e-14 on purpose: double rounding of two algebraically equal
  // expressions, each with a quotient of small differences (1 − E1 ~ 1e-2), plus the recursion's
  // residual (≤ 2e-14); an error in the formula is at least 1e-6.
  EXPECT_LE(worst, 1e-12);
}

// The amplitude a uniform object gets in the engine: the centre voxel of a uniform sphere rastered
// into the fine object (PD · steady state · e^{−TE/T2*}), through VoxelPhysics::terms.
TEST(FlipReference, UniformSphereAmplitudeAgainstTrByTrRecursion) {
  const std::vector<ErnstCase> cases = {
      {800, 10, 5, 10},  // the recursion's worked example: ~750 TRs to 1e-9
      {800, 7.5, 3.76, 8}, {400, 7.5, 3.76, 8}, {900, 7.5, 3.76, 8},  // fig9: flesh, rind, core
      {800, 10, 8, 10},    {600, 10, 8, 10},    {350, 10, 8, 10},     // fig8: flesh, leaf, bract
      {3000, 5, 3, 2},     {3000, 5, 3, 30},    {250, 20, 4, 60},
      {1500, 12, 4, 90},   {600, 15, 4, 150}};
  double worst = 0;
  long max_trs = 0;
  for (const ErnstCase& c : cases) {
    phantoms::Phantom ph = phantoms::make_phantom("sphere");
    ph.tissues[1].t1_ms = c.t1_ms;
    ph.tissues[1].t2star_ms = 40;
    Protocol p = preset_protocol("quick");
    p.matrix = {16, 16, 8};
    p.voxel_mm = {8, 8, 16};
    p.tr_ms = c.tr_ms;
    p.te_ms = c.te_ms;
    p.flip_deg = c.flip_deg;
    p.validate("test");
    const ScanPlan plan = plan_fixed(p, {}, Eigen::Matrix3d::Identity());
    EngineOptions o;
    o.physics.effects = Effects::none();
    o.accuracy.max_spacing_mm = 4;
    const FineObject obj = build_fine_object(plan, ph, o, choose_fine_grid(plan, ph, o));
    const std::array<int, 3> ci = obj.grid.centre_index();
    const std::uint32_t v = std::uint32_t(obj.grid.index(ci[0], ci[1], ci[2]));
    ASSERT_LT(obj.grid.centre_voxel_mm().norm(), 10.0);  // deep inside the 50 mm sphere
    const auto scanner = phantoms::ScannerGeometry::defaults(1);
    VoxelPhysics phys(obj, ph, scanner, p, o.physics.effects, 1, plan.centre_mm);
    VoxelTerms out;
    phys.terms(v, phys.frame({}), 0, 1, out);
    const Recursion r = spoiled_gre_recursion(c.flip_deg * kDeg, c.tr_ms, c.t1_ms);
    const double expected = ph.tissues[1].pd * r.signal * std::exp(-c.te_ms / 40.0);
    const double rel = std::abs(double(out.amp) - expected) / expected;
    std::printf(
        "uniform sphere T1 %.0f ms TR %.1f ms flip %.0f deg: engine %.8f, recursion "
        "(%ld TRs) %.8f, relative %.1e\n",
        c.t1_ms, c.tr_ms, c.flip_deg, double(out.amp), r.trs, expected, rel);
    worst = std::max(worst, rel);
    max_trs = std::max(max_trs, r.trs);
  }
  std::printf("uniform sphere amplitude: max relative error %.2e (bound 1.2e-7), up to %ld TRs\n",
              worst, max_trs);
  // The raster's m0 and the amplitude are floats: two roundings of at most 2^-24 = 6e-8 each.
  EXPECT_LE(worst, 1.2e-7);
}

}  // namespace
