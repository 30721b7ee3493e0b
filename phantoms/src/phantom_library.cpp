// Additive test phantoms with exact analytic Fourier transforms: sphere, ellipsoids, cylinder, rod
// and the 3D Shepp–Logan of Koay, Sarlls & Özarslan, MRM 58:430 (2007), Table 1, scaled to ~180 mm.
#include <array>

#include "shapes.hpp"

namespace pmc::phantoms {
namespace {

using V = Eigen::Vector3d;

constexpr double kRodHalfLengthMm = 1000;

Tissue air() { return {"air", 0.0, 0.0, 0.0, 0.36}; }
Tissue gel(const std::string& name, double pd, double t1_ms, double t2star_ms) {
  return {name, pd, t1_ms, t2star_ms, -9.05};
}

}  // namespace

Phantom make_sphere() {
  Phantom p;
  p.name = "sphere";
  p.additive = true;
  p.tissues = {air(), gel("gel", 1.0, 800.0, 40.0)};
  p.primitives = {make_primitive(ShapeKind::kEllipsoid, V::Zero(), V::Constant(50.0),
                                 Eigen::Matrix3d::Identity(), 1)};
  return p;
}

Phantom make_ellipsoids() {
  Phantom p;
  p.name = "ellipsoids";
  p.additive = true;
  p.tissues = {air(), gel("gel-a", 1.0, 800.0, 40.0), gel("gel-b", 0.8, 1200.0, 30.0),
               gel("gel-c", 0.6, 500.0, 20.0), gel("gel-d", 0.9, 1500.0, 60.0)};
  // Off-centre, obliquely rotated, partly overlapping: exercises every term of the pose formula.
  p.primitives = {
      make_primitive(ShapeKind::kEllipsoid, V(20, -10, 5), V(35, 22, 18),
                     rotation_deg(V(1, 1, 0), 30), 1),
      make_primitive(ShapeKind::kEllipsoid, V(-35, 15, -10), V(25, 15, 12),
                     rotation_deg(V(0, 1, 1), 50), 2),
      make_primitive(ShapeKind::kEllipsoid, V(-10, -30, 20), V(15, 10, 8),
                     rotation_deg(V(1, -1, 1), 70), 3),
      make_primitive(ShapeKind::kEllipsoid, V(45, 35, -15), V(12, 20, 10),
                     rotation_deg(V(0, 0, 1), 20), 4),
  };
  return p;
}

Phantom make_cylinder() {
  Phantom p;
  p.name = "cylinder";
  p.additive = true;
  p.tissues = {air(), gel("gel", 1.0, 800.0, 40.0)};
  // Radius 40 mm, 120 mm long along X (the readout axis, like the pineapple).
  p.primitives = {
      make_primitive(ShapeKind::kCylinder, V::Zero(), V(40, 40, 60), frame_with_z(V::UnitX()), 1)};
  return p;
}

Phantom make_rod() {
  Phantom p;
  p.name = "rod";
  p.additive = true;
  p.tissues = {air(), gel("gel", 1.0, 800.0, 40.0)};
  // Radius 20 mm along X, 2 m long: it runs through every grid up to 1333 mm along X (2000 mm once
  // the dipole field's 1.5× padding is added), so the susceptibility field sees an infinite
  // cylinder (docs/references.md, "Susceptibility (B0)").
  p.primitives = {make_primitive(ShapeKind::kCylinder, V::Zero(), V(20, 20, kRodHalfLengthMm),
                                 frame_with_z(V::UnitX()), 1)};
  return p;
}

Phantom make_shepp_logan() {
  struct Row {
    double x, y, z, a, b, c, theta_deg, rho;
  };
  // Koay et al. 2007, Table 1 (unit cube coordinates; theta about z).
  static constexpr std::array<Row, 10> kRows{{
      {0, 0, 0, 0.69, 0.92, 0.9, 0, 2.0},
      {0, 0, 0, 0.6624, 0.874, 0.88, 0, -0.8},
      {-0.22, 0, -0.25, 0.41, 0.16, 0.21, 108, -0.2},
      {0.22, 0, -0.25, 0.31, 0.11, 0.22, 72, -0.2},
      {0, 0.35, -0.25, 0.21, 0.25, 0.5, 0, 0.2},
      {0, 0.1, -0.25, 0.046, 0.046, 0.046, 0, 0.2},
      {-0.08, -0.65, -0.25, 0.046, 0.023, 0.02, 0, 0.1},
      {0.06, -0.65, -0.25, 0.046, 0.023, 0.02, 90, 0.1},
      {0.06, -0.105, 0.625, 0.056, 0.04, 0.1, 90, 0.2},
      {0, 0.1, 0.625, 0.056, 0.056, 0.1, 0, -0.2},
  }};
  constexpr double kScaleMm = 90.0;  // unit 1 → 90 mm: the head spans ~166 mm in y, inside 180 mm
  Phantom p;
  p.name = "shepp-logan";
  p.additive = true;
  p.tissues = {air()};
  for (std::size_t i = 0; i < kRows.size(); ++i) {
    const Row& r = kRows[i];
    // One label per ellipsoid so label maps show the structure; PD 1 so value = Σ rho.
    p.tissues.push_back(gel("sl-" + std::to_string(i + 1), 1.0, 1000.0, 50.0));
    p.primitives.push_back(make_primitive(
        ShapeKind::kEllipsoid, kScaleMm * V(r.x, r.y, r.z), kScaleMm * V(r.a, r.b, r.c),
        rotation_deg(V::UnitZ(), r.theta_deg), int(i + 1), r.rho));
  }
  return p;
}

}  // namespace pmc::phantoms
