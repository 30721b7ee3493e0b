// Receive coils against Biot–Savart along the wire (docs/references.md, "Coils"): the product's
// closed-form loop field (complete elliptic integrals, phantoms/src/scanner.cpp) and the engine's
// trilinearly interpolated coil table (seqsim/src/coil_maps.cpp, reached through VoxelPhysics)
// against B = (a/2π)∮ dl × R/|R|³ summed along the wire in the test, turned into the documented
// receive sensitivity (Bx − iBy)/2 · e^{iφ_c}.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <random>
#include <vector>

#include "biot_savart.hpp"
#include "pmc/phantoms/phantom.hpp"
#include "pmc/phantoms/scanner.hpp"
#include "pmc/seqsim/engine.hpp"
#include "pmc/seqsim/fine_object.hpp"
#include "pmc/seqsim/protocol.hpp"
#include "pmc/seqsim/scan_plan.hpp"

namespace {

using namespace pmc;
using reference::Wire;
using V3 = Eigen::Vector3d;

// Midpoint rule along the wire: N ≫ a/d for every point used (a = 40 mm, d ≥ 15 mm here), and
// the convergence is geometric, so 1024 segments are at double precision (checked against 2048).
constexpr int kSegments = 1024;

std::vector<Wire> wires(const phantoms::ScannerGeometry& scanner, int segments) {
  std::vector<Wire> w;
  for (const auto& loop : reference::loops_of(scanner)) w.emplace_back(loop, segments);
  return w;
}

// The pineapple's object points: labels with PD > 0 on a 1.5 mm centre-sample label raster, plus a
// 5³ lattice (corners included) of every box primitive of such a tissue: the crown's leaves are
// 1.4 mm thick, so the raster alone misses most of them, the object's points nearest the loops.
std::vector<V3> pineapple_points(const phantoms::Phantom& ph) {
  const Eigen::AlignedBox3d box = ph.bounds_mm();
  std::array<int, 3> n{};
  for (int a = 0; a < 3; ++a) n[size_t(a)] = int(std::ceil(box.sizes()[a] / 1.5)) + 3;
  const phantoms::Grid3 g = phantoms::Grid3::centred(n, V3::Constant(1.5), box.center());
  const std::vector<int> labels = phantoms::rasterize_labels(ph, g);
  std::vector<V3> pts;
  for (int k = 0; k < n[2]; ++k)
    for (int j = 0; j < n[1]; ++j)
      for (int i = 0; i < n[0]; ++i) {
        const int lab = labels[g.index(i, j, k)];
        if (lab > 0 && ph.tissues[size_t(lab)].pd > 0) pts.push_back(g.position_mm(i, j, k));
      }
  for (const auto& prim : ph.primitives) {
    if (prim.kind != phantoms::ShapeKind::kBox || !(ph.tissues[size_t(prim.tissue)].pd > 0))
      continue;
    for (int a = 0; a < 5; ++a)
      for (int b = 0; b < 5; ++b)
        for (int c = 0; c < 5; ++c) {
          const V3 unit(-1 + 0.5 * a, -1 + 0.5 * b, -1 + 0.5 * c);
          pts.push_back(prim.centre_mm +
                        prim.R_object_from_local * prim.semi_axes_mm.cwiseProduct(unit));
        }
  }
  return pts;
}

// The `count` object points nearest coil c's wire, nearest first.
std::vector<V3> nearest_to_wire(const std::vector<V3>& pts, const reference::Loop& loop,
                                size_t count) {
  std::vector<std::pair<double, size_t>> d;
  d.reserve(pts.size());
  for (size_t i = 0; i < pts.size(); ++i)
    d.emplace_back(reference::distance_to_wire(loop, pts[i]), i);
  std::partial_sort(d.begin(), d.begin() + long(count), d.end());
  std::vector<V3> out;
  for (size_t i = 0; i < count; ++i) out.push_back(pts[d[i].second]);
  return out;
}

double relative(std::complex<double> got, std::complex<double> ref) {
  return std::abs(got - ref) / std::abs(ref);
}

const phantoms::Phantom& pineapple() {
  static const phantoms::Phantom ph = phantoms::make_phantom("pineapple");
  return ph;
}
const std::vector<V3>& pineapple_object() {
  static const std::vector<V3> pts = pineapple_points(pineapple());
  return pts;
}

TEST(CoilReference, ClosedFormLoopFieldEqualsBiotSavartAlongTheWire) {
  const auto scanner = phantoms::ScannerGeometry::defaults(8);
  const std::vector<Wire> ref = wires(scanner, kSegments), ref2 = wires(scanner, 2 * kSegments);
  const int nc = int(ref.size());

  // Off axis: random points inside the ring (ρ ≤ 110 mm from the bore axis, |z| ≤ 80 mm), seen by
  // every coil from every angle.
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<V3> off_axis;
  while (off_axis.size() < 300) {
    const V3 x(110 * u(rng), 110 * u(rng), 80 * u(rng));
    if (std::hypot(x.x(), x.y()) <= 110) off_axis.push_back(x);
  }
  // Near each loop's own axis: depths 2–90 mm, on it and 1 or 10 mm off it (the closed form's
  // ρ → 0 branch and its neighbourhood), and a hair off it (1e-7 and 1e-3 mm).
  std::vector<std::pair<int, V3>> near_axis, hair;
  for (int c = 0; c < nc; ++c) {
    const auto& L = ref[size_t(c)].loop();
    V3 e1, e2;
    reference::loop_plane(L.normal, e1, e2);
    for (double depth : {2.0, 15.0, 40.0, 90.0}) {
      for (double rho : {0.0, 1.0, 10.0})
        near_axis.emplace_back(c, L.centre_mm + depth * L.normal + rho * (0.6 * e1 + 0.8 * e2));
      for (double rho : {1e-7, 1e-3})
        hair.emplace_back(c, L.centre_mm + depth * L.normal + rho * (0.6 * e1 + 0.8 * e2));
    }
  }
  // The object's points nearest each loop (the crown's leaf tips for the coils beside +X).
  const std::vector<V3>& obj = pineapple_object();
  std::vector<std::pair<int, V3>> nearest;
  double d_min = 1e9;
  for (int c = 0; c < nc; ++c)
    for (const V3& x : nearest_to_wire(obj, ref[size_t(c)].loop(), 20)) {
      nearest.emplace_back(c, x);
      d_min = std::min(d_min, reference::distance_to_wire(ref[size_t(c)].loop(), x));
    }

  // The reference's own convergence at its hardest points: N against 2N segments.
  double self = 0;
  for (const auto& [c, x] : nearest)
    self = std::max(self, relative(ref[size_t(c)].sensitivity(x), ref2[size_t(c)].sensitivity(x)));

  const auto worst = [&](const std::vector<std::pair<int, V3>>& pts) {
    double e = 0;
    for (const auto& [c, x] : pts)
      e = std::max(e, relative(scanner.coil_sensitivity(c, x), ref[size_t(c)].sensitivity(x)));
    return e;
  };
  std::vector<std::pair<int, V3>> off;
  for (const V3& x : off_axis)
    for (int c = 0; c < nc; ++c) off.emplace_back(c, x);
  const double e_off = worst(off), e_axis = worst(near_axis), e_hair = worst(hair),
               e_near = worst(nearest);
  std::printf(
      "coil closed form vs Biot-Savart (%d segments; against %d: %.1e): max relative error\n"
      "  off axis (%zu points x %d coils)            %.2e  bound 4e-11\n"
      "  near the loop axes (0, 1, 10 mm off; %zu)   %.2e  bound 4e-11\n"
      "  object points nearest the wires (%zu)       %.2e  bound 4e-11 (nearest %.1f mm)\n"
      "  1e-7 and 1e-3 mm off the loop axes (%zu)    %.2e  bound 1e-5\n",
      kSegments, 2 * kSegments, self, off_axis.size(), nc, e_off, near_axis.size(), e_axis,
      nearest.size(), e_near, d_min, hair.size(), e_hair);
  // Both sides are exact in double; a sign, factor or convention error is O(1). The closed form
  // loses a few digits to cancellation between K and E (1e-11 at 150-200 mm from a loop; the
  // reference's own rounding is ~1e-14), so 4e-11 is ~3x the worst measured figure; one bound
  // serves the three sets, so it is wider than the near-axis and nearest-point figures. The
  // reference's self-convergence bound (1e-13) is double rounding with margin.
  EXPECT_LT(self, 1e-13);
  EXPECT_LT(e_off, 4e-11);
  EXPECT_LT(e_axis, 4e-11);
  EXPECT_LT(e_near, 4e-11);
  // A hair off the axis the radial term c·z/ρ·(−K + …·E) cancels to O(ρ²) and its rounding grows
  // as 1/ρ: 3.9e-6 at 1e-7 mm (a radial field ~1e3x too large, in a tube no voxel of a real grid
  // meets except by chance). Bound at ~3x that.
  EXPECT_LT(e_hair, 1e-5);
  // The crown's tip (x ≈ 107 mm) is 18 mm inside the ring; its nearest wire (the loops at ±22.5°)
  // is 25 mm away.
  EXPECT_LT(d_min, 26.0) << "the object's nearest point should be at the crown's tip";
}

// The engine's coil table against Biot–Savart at the pineapple's points. Trilinear interpolation
// on a cell of side h errs by at most Σ_a (h²/8)·max_cell |∂²f/∂x_a²| for real f, so for the
// complex sensitivity the bound per point is Σ_a (h²/8)·(max|Re ∂_aa s| + max|Im ∂_aa s|), the
// second derivatives by central differences of the reference at the point and at the 8 corners of
// the ±h cube around it (which contains the table cell), plus the table's float rounding.
TEST(CoilReference, EngineCoilTableWithinItsTrilinearInterpolationBound) {
  const auto scanner = phantoms::ScannerGeometry::defaults(8);
  const int nc = int(scanner.coils.size());
  const std::vector<Wire> ref = wires(scanner, kSegments), coarse = wires(scanner, 256);
  const phantoms::Phantom& ph = pineapple();
  // The fine grid and table of a production scan (quick protocol, default options, the moving
  // scenarios' pivot).
  seqsim::EngineOptions o;
  o.physics.effects = seqsim::Effects::parse("coils");
  const seqsim::ScanPlan plan = seqsim::plan_fixed(seqsim::preset_protocol("quick"), {},
                                                   Eigen::Matrix3d::Identity(), V3(0, -3, 4));
  seqsim::FineObject obj;
  obj.grid = seqsim::choose_fine_grid(plan, ph, o);
  obj.m0.assign(obj.grid.size(), 1.0f);
  obj.label.assign(obj.grid.size(), 0);
  const seqsim::VoxelPhysics physics(obj, ph, scanner, plan.protocol, o.physics.effects, nc,
                                     plan.centre_mm, o.accuracy.coil_table_mm, 2);
  const double h = o.accuracy.coil_table_mm;
  // x_S = A·x_O(voxel 0) + shift: the table read at any scanner position through the engine's
  // own per-voxel path.
  const auto table_at = [&](const V3& x) {
    seqsim::PoseFrame f;
    f.shift_mm = x - obj.grid.position_mm(0, 0, 0);
    seqsim::VoxelTerms t;
    physics.terms(0, f, 0, nc, t);
    return t.coil;
  };

  const std::vector<V3>& all = pineapple_object();
  std::mt19937 rng(11);
  std::uniform_int_distribution<size_t> pick(0, all.size() - 1);
  std::vector<V3> pts;
  for (int i = 0; i < 600; ++i) pts.push_back(all[pick(rng)]);
  for (int c = 0; c < nc; ++c)
    for (const V3& x : nearest_to_wire(all, ref[size_t(c)].loop(), 8)) pts.push_back(x);

  double e_max = 0, ratio_max = 0, num = 0, den = 0, e_near = 0;
  int over = 0;
  const double step = 0.5;
  for (size_t p = 0; p < pts.size(); ++p) {
    const V3& x = pts[p];
    const auto got = table_at(x);
    for (int c = 0; c < nc; ++c) {
      const std::complex<double> s = ref[size_t(c)].sensitivity(x);
      const double err = std::abs(std::complex<double>(got[size_t(c)]) - s);
      double bound = 0;
      for (int a = 0; a < 3; ++a) {
        double re = 0, im = 0;
        for (int corner = 0; corner < 9; ++corner) {
          V3 y = x;
          if (corner < 8)
            y += h * V3(corner & 1 ? 1 : -1, corner & 2 ? 1 : -1, corner & 4 ? 1 : -1);
          const V3 e = step * V3::Unit(a);
          const std::complex<double> d2 =
              (coarse[size_t(c)].sensitivity(y + e) - 2.0 * coarse[size_t(c)].sensitivity(y) +
               coarse[size_t(c)].sensitivity(y - e)) /
              (step * step);
          re = std::max(re, std::abs(d2.real()));
          im = std::max(im, std::abs(d2.imag()));
        }
        bound += h * h / 8 * (re + im);
      }
      bound += 1e-6 * std::abs(s);  // the table's complex<float> values and weights
      if (err > bound) ++over;
      e_max = std::max(e_max, err / std::abs(s));
      ratio_max = std::max(ratio_max, err / bound);
      if (p >= 600) e_near = std::max(e_near, err / std::abs(s));
      num += err * err;
      den += std::norm(s);
    }
  }
  const double normwise = std::sqrt(num / den);
  std::printf(
      "coil table (%.0f mm, trilinear) vs Biot-Savart at %zu pineapple points x %d coils: max "
      "relative error %.2e (bound 1.5e-2), at the points nearest the wires %.2e, normwise %.2e "
      "(bound 3e-3); max error / trilinear bound %.2f (bound 1)\n",
      h, pts.size(), nc, e_max, e_near, normwise, ratio_max);
  // The interpolation bound is a theorem, not a fit: the measured error reaches a third of it
  // (the bound takes the largest curvature over a ±h cube and adds |Re| and |Im|).
  EXPECT_EQ(over, 0) << "points x coils over their trilinear bound";
  EXPECT_LT(e_max, 1.5e-2);
  EXPECT_LT(normwise, 3e-3);
}

}  // namespace
