#pragma once
// The scanner as the simulated world sees it. Every position is in the SCANNER frame S (mm):
// +X across the bore, +Y up (against gravity), +Z along the bore with B0 along +Z (nominal).
#include <Eigen/Core>
#include <complex>
#include <vector>

namespace pmc::phantoms {

struct CoilElement {
  Eigen::Vector3d centre_mm;  // loop centre
  Eigen::Vector3d normal;     // unit loop normal (pointing at the object)
  double radius_mm = 60;
  double phase_rad = 0;  // constant receive phase of the channel
};

struct ScannerGeometry {
  double b0_tesla = 3.0;
  double gravity_mps2 = 9.80665;
  Eigen::Vector3d b0_nominal{0, 0, 1};        // configuration values, not literals in code
  Eigen::Vector3d gravity_nominal{0, -1, 0};  // direction of g (pointing down)
  // Imperfections: B0 tilted from gradient Z about an axis in XY; gravity tilted out of the YZ
  // plane.
  double b0_tilt_deg = 0;
  double b0_tilt_azimuth_deg = 0;
  double gravity_tilt_deg = 0;
  std::vector<CoilElement> coils;
  double b1_gradient_per_mm = 0;  // B1+ scale = 1 + quadratic/linear terms below (scanner fixed)
  Eigen::Vector3d b1_linear_per_mm = Eigen::Vector3d::Zero();
  double b1_quadratic_per_mm2 = 0;
  // Shim residual (scanner fixed): offset + linear + quadratic, in Hz.
  double shim_offset_hz = 0;
  Eigen::Vector3d shim_linear_hz_per_mm = Eigen::Vector3d::Zero();
  Eigen::Matrix3d shim_quadratic_hz_per_mm2 = Eigen::Matrix3d::Zero();
  double gradnl_strength = 0;  // 0 = ideal gradients

  Eigen::Vector3d b0_direction() const;       // unit, with tilt
  Eigen::Vector3d gravity_direction() const;  // unit, with tilt (points down)
  double b1_scale(const Eigen::Vector3d& x_mm) const;
  std::complex<double> coil_sensitivity(int coil, const Eigen::Vector3d& x_mm) const;
  double shim_residual_hz(const Eigen::Vector3d& x_mm) const;
  Eigen::Vector3d gradnl_displacement_mm(const Eigen::Vector3d& x_mm) const;
  double larmor_hz_per_ppm() const;  // γ·B0·1e-6

  // Defaults: n_coils elements on a ring around the bore axis, mild B1+ and shim residuals,
  // no tilts (tilts are set by the board's imperfection profiles).
  static ScannerGeometry defaults(int n_coils = 8);
};

}  // namespace pmc::phantoms
