#include "gradnl_sampler.hpp"

#include <cmath>

namespace pmc::seqsim::detail {

MappedSampler::MappedSampler(const phantoms::Phantom& phantom, std::vector<double> tissue_values,
                             const Eigen::Vector3d& h_mm, int supersample)
    : phantom_(phantom), values_(std::move(tissue_values)) {
  for (const auto& p : phantom.primitives)
    prims_.push_back(
        {p.semi_axes_mm.cwiseInverse().asDiagonal() * p.R_object_from_local.transpose(),
         p.centre_mm, p.kind, p.tissue, p.amplitude, 1.0 / p.semi_axes_mm.minCoeff(),
         p.bounds_mm()});
  const int ss = supersample;
  for (int c = 0; c < ss; ++c)
    for (int b = 0; b < ss; ++b)
      for (int a = 0; a < ss; ++a)
        offsets_.push_back(
            Eigen::Vector3d((a + 0.5) / ss - 0.5, (b + 0.5) / ss - 0.5, (c + 0.5) / ss - 0.5)
                .cwiseProduct(h_mm));
  for (int c = 0; c < 8; ++c)
    corners_[size_t(c)] =
        0.5 *
        Eigen::Vector3d((c & 1) ? 1 : -1, (c & 2) ? 1 : -1, (c & 4) ? 1 : -1).cwiseProduct(h_mm);
}

void MappedSampler::select(const Eigen::AlignedBox3d& region, std::vector<int>& cand) const {
  cand.clear();
  for (size_t i = 0; i < prims_.size(); ++i)
    if (prims_[i].box.intersects(region)) cand.push_back(int(i));
}

Eigen::Vector3d MappedSampler::half_extent(const Eigen::Matrix3d& M) const {
  return M.cwiseAbs() * corners_[7];
}

bool MappedSampler::inside(const Prim& p, const Eigen::Vector3d& x) {
  const Eigen::Vector3d u = p.to_unit * (x - p.centre);
  switch (p.kind) {
    case phantoms::ShapeKind::kEllipsoid:
      return u.squaredNorm() <= 1.0;
    case phantoms::ShapeKind::kCylinder:
      return u.x() * u.x() + u.y() * u.y() <= 1.0 && std::abs(u.z()) <= 1.0;
    case phantoms::ShapeKind::kBox:
      return u.cwiseAbs().maxCoeff() <= 1.0;
  }
  return false;
}

bool MappedSampler::textured(int label) const {
  return phantom_.pd_texture && (phantom_.texture_tissue < 0 || phantom_.texture_tissue == label);
}

double MappedSampler::texture(int label, const Eigen::Vector3d& x) const {
  return textured(label) ? phantom_.pd_texture(x) : 1.0;
}

double MappedSampler::sub_sample(const std::vector<int>& list, int base_label, double base_sum,
                                 const Eigen::Vector3d& x) const {
  if (phantom_.additive) {
    double sum = base_sum;
    for (int i : list) {
      const Prim& p = prims_[size_t(i)];
      if (inside(p, x)) sum += p.amplitude * values_[size_t(p.tissue)] * texture(p.tissue, x);
    }
    return sum;
  }
  int l = base_label;
  for (auto it = list.rbegin(); it != list.rend(); ++it)
    if (inside(prims_[size_t(*it)], x)) {
      l = prims_[size_t(*it)].tissue;
      break;
    }
  return values_[size_t(l)] * texture(l, x);
}

void MappedSampler::sample(const MappedVoxel& v, const std::vector<int>& cand,
                           std::vector<int>& list, double& value, int& label) const {
  std::array<Eigen::Vector3d, 8> corners;
  double r2 = 0;
  for (size_t c = 0; c < 8; ++c) {
    const Eigen::Vector3d off = v.M * corners_[c];
    corners[c] = v.centre_mm + off;
    r2 = std::max(r2, off.squaredNorm());
  }
  const double radius = std::sqrt(r2) * 1.000001;
  const bool additive = phantom_.additive;
  list.clear();
  int base_label = 0;
  double base_sum = 0;
  for (int i : cand) {
    const Prim& p = prims_[size_t(i)];
    // A ball of radius r maps into a ball of radius r·max(1/a) in unit coordinates.
    const Eigen::Vector3d u = p.to_unit * (v.centre_mm - p.centre);
    const double d = p.kind == phantoms::ShapeKind::kEllipsoid ? u.norm() - 1
                     : p.kind == phantoms::ShapeKind::kBox
                         ? u.cwiseAbs().maxCoeff() - 1
                         : std::max(std::hypot(u.x(), u.y()) - 1, std::abs(u.z()) - 1);
    if (d > radius * p.inv_min_semi) continue;
    bool all_in = true;
    for (const auto& c : corners) all_in = all_in && inside(p, c);
    if (all_in && additive && !textured(p.tissue)) {
      base_sum += p.amplitude * values_[size_t(p.tissue)];
    } else if (all_in && !additive) {
      list.clear();  // painter order: it hides everything before it
      base_label = p.tissue;
    } else {
      list.push_back(i);
    }
  }
  // Label: the last primitive containing the centre (rasterize_labels' rule, for additive phantoms
  // too).
  label = additive ? 0 : base_label;
  const std::vector<int>& scan = additive ? cand : list;
  for (auto it = scan.rbegin(); it != scan.rend(); ++it)
    if (inside(prims_[size_t(*it)], v.centre_mm)) {
      label = prims_[size_t(*it)].tissue;
      break;
    }
  if (list.empty() && (additive || !textured(base_label))) {
    value = additive ? base_sum : values_[size_t(base_label)];
    return;
  }
  double acc = 0;
  for (const auto& off : offsets_)
    acc += sub_sample(list, base_label, base_sum, v.centre_mm + v.M * off);
  value = acc / double(offsets_.size());
}

}  // namespace pmc::seqsim::detail
