// The digital pineapple: a painter's description in the OBJECT frame (long axis X, crown at +X).
// Painter order (later wins): rind body → fruitlet bumps (rind) → flesh → core → bracts →
// floral cavities (air) → crown. Geometry and tissue values: docs/phantoms.md, docs/tissues.md.
#include <cmath>
#include <numbers>

#include "shapes.hpp"

namespace pmc::phantoms {
namespace {

using V = Eigen::Vector3d;
using M3 = Eigen::Matrix3d;

enum Label { kAir = 0, kRind, kFlesh, kCore, kBract, kLeaf, kCavity, kLabels };

// Body: slightly flattened in Z so that even the bare body has no rotational symmetry about X.
const V kBodySemiMm(75.0, 50.0, 48.0);
constexpr double kRindMm = 4.0;
constexpr double kCoreRadiusMm = 12.5;
constexpr int kFruitlets = 150;
constexpr double kGoldenAngle = std::numbers::pi * (3.0 - 2.2360679774997896964);  // 137.5°

std::vector<Tissue> pineapple_tissues() {
  std::vector<Tissue> t(kLabels);
  t[kAir] = {"air", 0.0, 0.0, 0.0, 0.36};
  t[kRind] = {"rind", 0.55, 400.0, 8.0, -9.05};
  t[kFlesh] = {"flesh", 0.90, 800.0, 30.0, -9.05};
  t[kCore] = {"core", 0.75, 900.0, 25.0, -9.05};
  t[kBract] = {"bract", 0.35, 350.0, 5.0, -9.05};
  t[kLeaf] = {"leaf", 0.60, 600.0, 6.0, -9.05};
  t[kCavity] = {"cavity", 0.0, 0.0, 0.0, 0.36};
  return t;
}

// Fruitlet n of the golden-angle lattice: the surface point, its outward normal and the local
// "up the fruit" tangent (towards +X). Axial positions are spaced evenly in arc-length-like
// cos θ over |u_x| ≤ 0.88, so the eyes cover the sides and leave the poles, as on the fruit.
struct Site {
  V point, normal, up;
};

Site fruitlet_site(int n) {
  const double ux = -0.88 + 1.76 * (n + 0.5) / kFruitlets;
  const double s = std::sqrt(1.0 - ux * ux);
  const double phi = n * kGoldenAngle;
  const V u(ux, s * std::cos(phi), s * std::sin(phi));
  Site site;
  site.point = kBodySemiMm.cwiseProduct(u);
  site.normal = u.cwiseQuotient(kBodySemiMm).normalized();  // gradient of the ellipsoid equation
  site.up = (V::UnitX() - V::UnitX().dot(site.normal) * site.normal).normalized();
  return site;
}

// Local frame with z = normal, x = up (towards the crown), y = z × x.
M3 site_frame(const Site& s) {
  M3 R;
  R.col(0) = s.up;
  R.col(1) = s.normal.cross(s.up);
  R.col(2) = s.normal;
  return R;
}

void add_bumps(Phantom& p) {
  for (int n = 0; n < kFruitlets; ++n) {
    const Site s = fruitlet_site(n);
    // A flattened lens centred 1 mm under the surface: ~3 mm of relief, ~15 mm across.
    p.primitives.push_back(make_primitive(ShapeKind::kEllipsoid, s.point - 1.0 * s.normal,
                                          V(8.0, 7.0, 4.0), site_frame(s), kRind));
  }
}

void add_bracts_and_cavities(Phantom& p) {
  for (int n = 0; n < kFruitlets; ++n) {
    const Site s = fruitlet_site(n);
    const M3 R = site_frame(s);
    // The bract: a thin scale on the lower (−X) side of each eye, tilted 25° off the surface.
    const M3 tilt = rotation_deg(R.col(1), -25.0);
    p.primitives.push_back(make_primitive(ShapeKind::kEllipsoid,
                                          s.point + 2.0 * s.normal - 4.0 * s.up, V(4.5, 4.0, 0.9),
                                          tilt * R, kBract));
    // The floral cavity: a small air pocket just under the eye, elongated along the normal.
    p.primitives.push_back(make_primitive(ShapeKind::kEllipsoid, s.point - 2.5 * s.normal,
                                          V(1.6, 1.4, 2.6), R, kCavity));
  }
}

// A short crown (≤ 40 mm beyond the body): a stub and 13 thin leaves fanned out from +X on the
// golden angle, each 22–34 mm long and tilted 8–22° from the axis.
void add_crown(Phantom& p) {
  const V base(kBodySemiMm.x() - 2.0, 0, 0);
  p.primitives.push_back(make_primitive(ShapeKind::kCylinder, base + V(3.0, 0, 0), V(7.0, 6.5, 4.0),
                                        frame_with_z(V::UnitX()), kLeaf));
  for (int n = 0; n < 13; ++n) {
    const double phi = n * kGoldenAngle;
    const double tilt_deg = 8.0 + 14.0 * ((n * 7) % 13) / 12.0;
    const double length_mm = 22.0 + 12.0 * ((n * 5) % 13) / 12.0;
    const V radial(0, std::cos(phi), std::sin(phi));
    const double t = tilt_deg * std::numbers::pi / 180.0;
    const V dir = std::cos(t) * V::UnitX() + std::sin(t) * radial;
    M3 R;
    R.col(2) = dir;                       // leaf length
    R.col(0) = V::UnitX().cross(radial);  // leaf width: tangential
    R.col(1) = R.col(2).cross(R.col(0));  // leaf thickness
    p.primitives.push_back(make_primitive(ShapeKind::kBox,
                                          base + 0.5 * length_mm * dir + 3.0 * radial,
                                          V(2.6, 0.7, 0.5 * length_mm), R, kLeaf));
  }
}

// Plain complex arithmetic: std::complex's operator* carries NaN/inf recovery branches that
// cost more than the products here, where every value is finite and of unit modulus.
struct Cis {
  double re, im;
  Cis operator*(const Cis& o) const { return {re * o.re - im * o.im, re * o.im + im * o.re}; }
};

// e^{iθ} for |θ| ≲ 4 to ~1e-8: Taylor of θ/16, then four squarings (libm's sincos was most of the
// rasteriser's time, as the texture is evaluated for every flesh sub-sample).
Cis cis(double theta) {
  const double z = theta / 16.0, z2 = z * z;
  Cis e{1.0 - z2 / 2.0 * (1.0 - z2 / 12.0 * (1.0 - z2 / 30.0)),
        z * (1.0 - z2 / 6.0 * (1.0 - z2 / 20.0 * (1.0 - z2 / 42.0)))};
  for (int i = 0; i < 4; ++i) e = e * e;
  return e;
}

// Radial fibres in the flesh: angular modulation about the core that twists slowly with radius
// and position along X. Period ~7.5° at 48 fibres; amplitude ±6 % of PD. e^{i48φ} and e^{i77φ}
// come from powers of (y + iz)/r rather than atan2 and cos.
double fibre_texture(const V& x) {
  const double r2 = x.y() * x.y() + x.z() * x.z();
  if (r2 == 0) return 1.0;
  const double inv_r = 1.0 / std::sqrt(r2);
  const Cis e1{x.y() * inv_r, x.z() * inv_r};
  const Cis e2 = e1 * e1, e4 = e2 * e2, e8 = e4 * e4, e16 = e8 * e8, e32 = e16 * e16;
  const Cis e48 = e32 * e16, e77 = (e32 * e32) * (e8 * e4) * e1;
  return 1.0 + 0.036 * (e48 * cis(0.05 * r2 * inv_r)).re +
         0.024 * (e77 * cis(0.9 - 0.03 * x.x())).re;
}

}  // namespace

Phantom make_pineapple() {
  Phantom p;
  p.name = "pineapple";
  p.additive = false;
  p.tissues = pineapple_tissues();
  const M3 I = M3::Identity();
  p.primitives.push_back(make_primitive(ShapeKind::kEllipsoid, V::Zero(), kBodySemiMm, I, kRind));
  add_bumps(p);
  p.primitives.push_back(make_primitive(ShapeKind::kEllipsoid, V::Zero(),
                                        kBodySemiMm - V::Constant(kRindMm), I, kFlesh));
  p.primitives.push_back(make_primitive(ShapeKind::kCylinder, V::Zero(),
                                        V(kCoreRadiusMm, kCoreRadiusMm, 64.0),
                                        frame_with_z(V::UnitX()), kCore));
  add_bracts_and_cavities(p);
  add_crown(p);
  p.pd_texture = fibre_texture;
  p.texture_tissue = kFlesh;
  return p;
}

}  // namespace pmc::phantoms
