// Scanner-frame fields: B0/gravity directions with tilts, B1+ scale, receive coils (Biot–Savart
// circular loops), shim residual and a gradient-nonlinearity displacement.
#include "pmc/phantoms/scanner.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numbers>

#include "pmc/core/error.hpp"
#include "pmc/core/limits.hpp"

namespace pmc::phantoms {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr double kGammaHzPerTesla = 42.577478518e6;  // proton γ/2π (CODATA 2018)

// Complete elliptic integrals K(k) and E(k) of modulus k by the arithmetic–geometric mean
// (Abramowitz & Stegun 17.6): K = π / (2·AGM(1, k')), E = K·(1 − Σ 2^(n−1) c_n²). Converges
// quadratically — ≤ 7 steps to double precision for k ≤ 1 − 1e-15 — where libstdc++'s
// comp_ellint_1/2 (Carlson's iterations) were a quarter of a fig9 scan's set-up (the coil table's 3
// M field evaluations).
void elliptic_ke(double k, double& K, double& E) {
  double a = 1, b = std::sqrt((1 - k) * (1 + k)), c = k, sum = 0.5 * k * k, weight = 0.5;
  for (int n = 0; n < 64 && std::abs(c) > 1e-17 * a; ++n) {
    c = 0.5 * (a - b);
    const double a_next = 0.5 * (a + b);
    b = std::sqrt(a * b);
    a = a_next;
    weight *= 2;
    sum += weight * c * c;
  }
  K = std::numbers::pi / (2 * a);
  E = K * (1 - sum);
}

// Field of a circular loop (radius a, axis +z, centred at 0) at (ρ, z), in units where the field
// at the loop centre is 1: B = (μ0 I/2a)·b. Closed form with complete elliptic integrals of the
// modulus k (Jackson / Simpson et al. 2001).
void loop_field(double a, double rho, double z, double& b_rho, double& b_z) {
  const double ap2 = (a + rho) * (a + rho) + z * z;
  const double am2 = (a - rho) * (a - rho) + z * z;
  const double k = std::sqrt(std::min(4.0 * a * rho / ap2, 1.0 - 1e-15));
  double K, E;
  elliptic_ke(k, K, E);
  const double c = a / (std::numbers::pi * std::sqrt(ap2));  // (μ0I/2π)/sqrt(ap2) over μ0I/2a
  b_z = c * (K + (a * a - rho * rho - z * z) / am2 * E);
  b_rho = rho < 1e-9 * a ? 0.0 : c * z / rho * (-K + (a * a + rho * rho + z * z) / am2 * E);
}

}  // namespace

Eigen::Vector3d ScannerGeometry::b0_direction() const {
  const double az = b0_tilt_azimuth_deg * kDeg;
  const Eigen::Vector3d axis(std::cos(az), std::sin(az), 0.0);  // tilt axis in the XY plane
  return (Eigen::AngleAxisd(b0_tilt_deg * kDeg, axis) * b0_nominal).normalized();
}

Eigen::Vector3d ScannerGeometry::gravity_direction() const {
  // Rotating about the bore axis Z tips g out of the YZ plane by exactly gravity_tilt_deg.
  return (Eigen::AngleAxisd(gravity_tilt_deg * kDeg, Eigen::Vector3d::UnitZ()) * gravity_nominal)
      .normalized();
}

double ScannerGeometry::b1_scale(const Eigen::Vector3d& x_mm) const {
  return 1.0 + b1_linear_per_mm.dot(x_mm) + b1_gradient_per_mm * x_mm.z() +
         b1_quadratic_per_mm2 * x_mm.squaredNorm();
}

std::complex<double> ScannerGeometry::coil_sensitivity(int coil,
                                                       const Eigen::Vector3d& x_mm) const {
  if (coil < 0 || coil >= int(coils.size()))
    throw internal_error("scanner: coil " + std::to_string(coil) + " out of range 0.." +
                         std::to_string(int(coils.size()) - 1));
  const CoilElement& c = coils[std::size_t(coil)];
  const Eigen::Vector3d r = x_mm - c.centre_mm;
  const double z = r.dot(c.normal);
  const Eigen::Vector3d radial = r - z * c.normal;
  const double rho = radial.norm();
  double b_rho = 0, b_z = 0;
  loop_field(c.radius_mm, rho, z, b_rho, b_z);
  Eigen::Vector3d b = b_z * c.normal;
  if (rho > 0) b += b_rho * radial / rho;
  // Receive sensitivity ∝ the negatively rotating transverse component, B1− = (Bx − iBy)/2,
  // for B0 along +Z; the per-channel phase models cable and preamplifier delays.
  const std::complex<double> b1_minus = 0.5 * std::complex<double>(b.x(), -b.y());
  return b1_minus * std::polar(1.0, c.phase_rad);
}

double ScannerGeometry::shim_residual_hz(const Eigen::Vector3d& x_mm) const {
  return shim_offset_hz + shim_linear_hz_per_mm.dot(x_mm) +
         x_mm.dot(shim_quadratic_hz_per_mm2 * x_mm);
}

Eigen::Vector3d ScannerGeometry::gradnl_displacement_mm(const Eigen::Vector3d& x_mm) const {
  if (gradnl_strength == 0) return Eigen::Vector3d::Zero();
  // Third-order terms as in a real gradient's spherical-harmonic residual; gradnl_strength = the
  // displacement (mm) of a point 100 mm off-centre along X.
  const Eigen::Vector3d u = x_mm / 100.0;
  const double rt2 = u.x() * u.x() + u.y() * u.y();
  return gradnl_strength *
         Eigen::Vector3d(u.x() * rt2, u.y() * rt2, u.z() * (u.z() * u.z() - 0.5 * rt2));
}

double ScannerGeometry::larmor_hz_per_ppm() const { return kGammaHzPerTesla * b0_tesla * 1e-6; }

ScannerGeometry ScannerGeometry::defaults(int n_coils) {
  if (n_coils < 1 || n_coils > core::kMaxCoils)
    throw bad_input("scanner: n_coils=" + std::to_string(n_coils) + " must be in " +
                    core::range_text(core::kMaxCoils));
  ScannerGeometry g;
  // A head-coil-sized ring (radius 125 mm around the bore axis, loops of radius 40 mm facing the
  // axis): the pineapple's crown reaches x ≈ 107 mm, so the ring must clear it.
  constexpr double kRingRadiusMm = 125.0;
  for (int i = 0; i < n_coils; ++i) {
    const double phi = 2 * std::numbers::pi * (i + 0.5) / n_coils;
    CoilElement c;
    c.centre_mm = kRingRadiusMm * Eigen::Vector3d(std::cos(phi), std::sin(phi), 0.0);
    c.normal = -c.centre_mm.normalized();
    c.radius_mm = 40.0;
    c.phase_rad = std::remainder(1.3 * i + 0.4, 2 * std::numbers::pi);
    g.coils.push_back(c);
  }
  // B1+: centre-bright at 3 T, 1 at the isocentre, 0.90 at 75 mm (the pineapple's tip), with a
  // 2 % vertical tilt across 100 mm: "±10 %" over the object.
  g.b1_quadratic_per_mm2 = -0.10 / (75.0 * 75.0);
  g.b1_linear_per_mm = Eigen::Vector3d(0.0, 2e-4, 0.0);
  // Shim residual after a second-order shim: a few Hz over the object.
  g.shim_offset_hz = 1.5;
  g.shim_linear_hz_per_mm = Eigen::Vector3d(0.02, -0.015, 0.01);
  g.shim_quadratic_hz_per_mm2 = Eigen::Vector3d(3e-4, -2e-4, -1e-4).asDiagonal();
  g.shim_quadratic_hz_per_mm2(0, 1) = g.shim_quadratic_hz_per_mm2(1, 0) = 1e-4;
  // Uncorrected gradient nonlinearity (simulated only with the opt-in effect gradnl): 2 mm at
  // 100 mm off-centre, between a modern whole-body set (~1 mm) and compact head gradients that
  // trade linearity for strength (docs/phantoms.md).
  g.gradnl_strength = 2.0;
  return g;
}

}  // namespace pmc::phantoms
