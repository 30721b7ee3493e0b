#pragma once
// The reference field of a circular receive loop, integrated along the wire (Biot–Savart, midpoint
// rule in the loop angle), and the receive sensitivity derived from it. Shares nothing with the
// product's closed form (phantoms/src/scanner.cpp): only the loop's geometry (centre, normal,
// radius, channel phase) is read from the configuration.
#include <Eigen/Geometry>
#include <cmath>
#include <complex>
#include <numbers>
#include <vector>

#include "pmc/phantoms/scanner.hpp"

namespace reference {

struct Loop {
  Eigen::Vector3d centre_mm;
  Eigen::Vector3d normal;  // unit; the current circulates right-handed about it
  double radius_mm = 0;
  double phase_rad = 0;  // constant receive phase of the channel
};

// Two unit vectors u, v spanning the loop's plane with u × v = n.
inline void loop_plane(const Eigen::Vector3d& n, Eigen::Vector3d& u, Eigen::Vector3d& v) {
  const Eigen::Vector3d e =
      std::abs(n.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  u = n.cross(e).normalized();
  v = n.cross(u);
}

// B(x) = μ0 I/(4π) ∮ dl × (x − l)/|x − l|³ in units of the field at the loop centre, μ0 I/(2a):
// B = (a/2π) ∮ dl × R/|R|³, with l(φ) = c + a(cos φ u + sin φ v), dl = a(−sin φ u + cos φ v) dφ,
// summed at the midpoints φ_m = (m + ½)·2π/N. The integrand is smooth and periodic in φ, so the
// rule converges geometrically, roughly as e^{−N·d/a} for a point at distance d from the wire.
class Wire {
 public:
  Wire(const Loop& loop, int segments) : loop_(loop) {
    Eigen::Vector3d u, v;
    loop_plane(loop.normal, u, v);
    const double a = loop.radius_mm, dphi = 2 * std::numbers::pi / segments;
    for (int m = 0; m < segments; ++m) {
      const double phi = (m + 0.5) * dphi, c = std::cos(phi), s = std::sin(phi);
      points_.push_back(loop.centre_mm + a * (c * u + s * v));
      dl_.push_back(a * dphi * (-s * u + c * v));
    }
  }
  const Loop& loop() const { return loop_; }
  Eigen::Vector3d field(const Eigen::Vector3d& x_mm) const {
    double bx = 0, by = 0, bz = 0;
    for (std::size_t m = 0; m < points_.size(); ++m) {
      const double rx = x_mm.x() - points_[m].x(), ry = x_mm.y() - points_[m].y(),
                   rz = x_mm.z() - points_[m].z();
      const double r2 = rx * rx + ry * ry + rz * rz, w = 1 / (r2 * std::sqrt(r2));
      const Eigen::Vector3d& d = dl_[m];
      bx += (d.y() * rz - d.z() * ry) * w;
      by += (d.z() * rx - d.x() * rz) * w;
      bz += (d.x() * ry - d.y() * rx) * w;
    }
    return loop_.radius_mm / (2 * std::numbers::pi) * Eigen::Vector3d(bx, by, bz);
  }
  // Receive sensitivity: the negatively rotating transverse component for B0 along +Z,
  // B1− = (Bx − iBy)/2, times the channel's phase e^{iφ_c} (docs/phantoms.md, Scanner geometry).
  std::complex<double> sensitivity(const Eigen::Vector3d& x_mm) const {
    const Eigen::Vector3d b = field(x_mm);
    return 0.5 * std::complex<double>(b.x(), -b.y()) * std::polar(1.0, loop_.phase_rad);
  }

 private:
  Loop loop_;
  std::vector<Eigen::Vector3d> points_, dl_;
};

// The loops of a scanner configuration (geometry and channel phase only).
inline std::vector<Loop> loops_of(const pmc::phantoms::ScannerGeometry& scanner) {
  std::vector<Loop> loops;
  for (const auto& c : scanner.coils)
    loops.push_back({c.centre_mm, c.normal.normalized(), c.radius_mm, c.phase_rad});
  return loops;
}

// Distance from x to the wire (the circle of radius a in the loop's plane).
inline double distance_to_wire(const Loop& loop, const Eigen::Vector3d& x_mm) {
  const Eigen::Vector3d r = x_mm - loop.centre_mm;
  const double z = r.dot(loop.normal);
  const double rho = (r - z * loop.normal).norm();
  return std::hypot(rho - loop.radius_mm, z);
}

}  // namespace reference
