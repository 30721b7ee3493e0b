#pragma once
// Private helpers shared by the primitive, phantom and raster code.
#include <Eigen/Core>
#include <cmath>

#include "pmc/phantoms/phantom.hpp"

namespace pmc::phantoms {

Eigen::Vector3d unit_coordinates(const Primitive& p, const Eigen::Vector3d& x_mm);
// Inline: the rasteriser calls this for every sub-sample and candidate.
inline bool unit_contains(ShapeKind kind, const Eigen::Vector3d& u) {
  switch (kind) {
    case ShapeKind::kEllipsoid:
      return u.squaredNorm() <= 1.0;
    case ShapeKind::kCylinder:
      return u.x() * u.x() + u.y() * u.y() <= 1.0 && std::abs(u.z()) <= 1.0;
    case ShapeKind::kBox:
      return u.cwiseAbs().maxCoeff() <= 1.0;
  }
  return false;
}

// Rotation matrices (object from local), angles in degrees, right-handed.
Eigen::Matrix3d rotation_deg(const Eigen::Vector3d& axis, double angle_deg);
// A local frame whose z axis is the unit vector `axis_z` (x, y chosen deterministically).
Eigen::Matrix3d frame_with_z(const Eigen::Vector3d& axis_z);

Primitive make_primitive(ShapeKind kind, const Eigen::Vector3d& centre_mm,
                         const Eigen::Vector3d& semi_axes_mm,
                         const Eigen::Matrix3d& R_object_from_local, int tissue,
                         double amplitude = 1.0);

// Builders for the named phantoms (phantom_library.cpp, pineapple.cpp).
Phantom make_sphere();
Phantom make_ellipsoids();
Phantom make_cylinder();
Phantom make_rod();
Phantom make_shepp_logan();
Phantom make_pineapple();

}  // namespace pmc::phantoms
