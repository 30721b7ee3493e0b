// The digital pineapple (painter's description, object frame, long axis along X).
#include "shapes.hpp"

namespace pmc::phantoms {

Phantom make_pineapple() {
  using V = Eigen::Vector3d;
  Phantom p;
  p.name = "pineapple";
  p.additive = false;
  p.tissues = {{"air", 0.0, 0.0, 0.0, 0.36}, {"rind", 0.6, 400, 8, -9.05}, {"flesh", 0.9, 800, 30, -9.05},
               {"core", 0.75, 900, 25, -9.05}};
  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
  p.primitives = {make_primitive(ShapeKind::kEllipsoid, V::Zero(), V(75, 50, 50), I, 1),
                  make_primitive(ShapeKind::kEllipsoid, V::Zero(), V(71, 46, 46), I, 2),
                  make_primitive(ShapeKind::kCylinder, V::Zero(), V(12.5, 12.5, 68), frame_with_z(V::UnitX()), 3)};
  return p;
}

}  // namespace pmc::phantoms
