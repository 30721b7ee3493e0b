// Phantom queries (label, value, analytic FT, bounds) and the name → builder table.
#include <algorithm>
#include <cmath>
#include <numbers>

#include "pmc/core/error.hpp"
#include "pmc/phantoms/phantom.hpp"
#include "shapes.hpp"

namespace pmc::phantoms {
namespace {

void check_values(const Phantom& p, const std::vector<double>& values) {
  if (values.size() < p.tissues.size())
    throw internal_error("phantom " + p.name + ": tissue_values has " +
                         std::to_string(values.size()) + " entries, expected " +
                         std::to_string(p.tissues.size()) + " (one per tissue label)");
}

bool textured(const Phantom& p, int label, bool with_texture) {
  return with_texture && p.pd_texture && (p.texture_tissue < 0 || p.texture_tissue == label);
}

}  // namespace

Eigen::Matrix3d rotation_deg(const Eigen::Vector3d& axis, double angle_deg) {
  return Eigen::AngleAxisd(angle_deg * std::numbers::pi / 180.0, axis.normalized())
      .toRotationMatrix();
}

Eigen::Matrix3d frame_with_z(const Eigen::Vector3d& axis_z) {
  const Eigen::Vector3d z = axis_z.normalized();
  const Eigen::Vector3d helper =
      std::abs(z.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  const Eigen::Vector3d x = (helper - helper.dot(z) * z).normalized();
  Eigen::Matrix3d R;
  R.col(0) = x;
  R.col(1) = z.cross(x);
  R.col(2) = z;
  return R;
}

Primitive make_primitive(ShapeKind kind, const Eigen::Vector3d& centre_mm,
                         const Eigen::Vector3d& semi_axes_mm,
                         const Eigen::Matrix3d& R_object_from_local, int tissue, double amplitude) {
  Primitive p;
  p.kind = kind;
  p.centre_mm = centre_mm;
  p.semi_axes_mm = semi_axes_mm;
  p.R_object_from_local = R_object_from_local;
  p.tissue = tissue;
  p.amplitude = amplitude;
  return p;
}

int Phantom::label_at(const Eigen::Vector3d& x_mm) const {
  for (auto it = primitives.rbegin(); it != primitives.rend(); ++it)
    if (it->contains(x_mm)) return it->tissue;
  return 0;
}

double Phantom::value_at(const Eigen::Vector3d& x_mm, const std::vector<double>& tissue_values,
                         bool with_texture) const {
  check_values(*this, tissue_values);
  if (!additive) {
    const int label = label_at(x_mm);
    const double v = tissue_values[std::size_t(label)];
    return textured(*this, label, with_texture) ? v * pd_texture(x_mm) : v;
  }
  double sum = 0;
  for (const auto& prim : primitives) {
    if (!prim.contains(x_mm)) continue;
    const double v = prim.amplitude * tissue_values[std::size_t(prim.tissue)];
    sum += textured(*this, prim.tissue, with_texture) ? v * pd_texture(x_mm) : v;
  }
  return sum;
}

std::complex<double> Phantom::fourier(const Eigen::Vector3d& k_per_mm,
                                      const std::vector<double>& tissue_values) const {
  if (!additive)
    throw bad_input("phantom " + name +
                    ": the analytic Fourier transform needs an additive phantom "
                    "(painter phantoms are rasterised)");
  check_values(*this, tissue_values);
  std::complex<double> sum = 0;
  for (const auto& prim : primitives) {
    const double w = prim.amplitude * tissue_values[std::size_t(prim.tissue)];
    if (w != 0) sum += w * prim.fourier(k_per_mm);
  }
  return sum;
}

Eigen::AlignedBox3d Phantom::bounds_mm() const {
  Eigen::AlignedBox3d box;  // empty
  for (const auto& prim : primitives)
    if (prim.tissue != 0) box.extend(prim.bounds_mm());
  return box;
}

int Phantom::label_of(const std::string& tissue_name) const {
  for (std::size_t i = 0; i < tissues.size(); ++i)
    if (tissues[i].name == tissue_name) return int(i);
  return -1;
}

std::vector<double> tissue_property(const Phantom& p, TissueProperty what) {
  std::vector<double> v;
  v.reserve(p.tissues.size());
  for (const auto& t : p.tissues) {
    switch (what) {
      case TissueProperty::kPd:
        v.push_back(t.pd);
        break;
      case TissueProperty::kT1:
        v.push_back(t.t1_ms);
        break;
      case TissueProperty::kT2star:
        v.push_back(t.t2star_ms);
        break;
      case TissueProperty::kChi:
        v.push_back(t.chi_ppm);
        break;
    }
  }
  return v;
}

Phantom transformed(const Phantom& p, const Eigen::Matrix3d& A, const Eigen::Vector3d& t_mm) {
  if (!A.allFinite() || (A.transpose() * A - Eigen::Matrix3d::Identity()).norm() > 1e-9 ||
      A.determinant() < 0)
    throw internal_error("phantom " + p.name + ": transformed() needs a proper rotation matrix A");
  Phantom out = p;
  for (auto& prim : out.primitives) {
    prim.centre_mm = A * prim.centre_mm + t_mm;
    prim.R_object_from_local = A * prim.R_object_from_local;
  }
  if (p.pd_texture) {
    const Eigen::Matrix3d At = A.transpose();
    out.pd_texture = [tex = p.pd_texture, At, t_mm](const Eigen::Vector3d& x) {
      return tex(At * (x - t_mm));
    };
  }
  return out;
}

std::vector<std::string> phantom_names() {
  return {"pineapple", "sphere", "ellipsoids", "cylinder", "rod", "shepp-logan"};
}

Phantom make_phantom(const std::string& name) {
  if (name == "pineapple") return make_pineapple();
  if (name == "sphere") return make_sphere();
  if (name == "ellipsoids") return make_ellipsoids();
  if (name == "cylinder") return make_cylinder();
  if (name == "rod") return make_rod();
  if (name == "shepp-logan") return make_shepp_logan();
  std::string known;
  for (const auto& n : phantom_names()) known += (known.empty() ? "" : "|") + n;
  throw bad_input("phantom: unknown name '" + name + "', expected one of " + known);
}

}  // namespace pmc::phantoms
