// Comparison metrics. SSIM follows Wang et al. (2004) in 3D: separable Gaussian window whose
// weights are renormalised where it leaves the volume, so borders are not darkened by zeros.
#include "pmc/recon/compare.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "pmc/core/error.hpp"

namespace pmc::recon {
namespace {

std::string size_str(const Image3& img) {
  return std::to_string(img.n[0]) + "x" + std::to_string(img.n[1]) + "x" + std::to_string(img.n[2]);
}

void check_same_grid(const Image3& a, const Image3& ref) {
  if (a.data.size() != a.size() || ref.data.size() != ref.size())
    throw internal_error("compare: image data size does not match its dimensions");
  if (a.n != ref.n)
    throw bad_input("compare: image size " + size_str(a) + " differs from the reference's " +
                    size_str(ref) + " (register or resample first)");
  if ((a.spacing_mm - ref.spacing_mm).cwiseAbs().maxCoeff() > 1e-3 * ref.spacing_mm.minCoeff())
    throw bad_input(
        "compare: voxel spacing differs from the reference's (register or resample first)");
}

double max_of(const Image3& img) {
  if (img.data.empty()) throw bad_input("compare: reference image is empty");
  return static_cast<double>(*std::max_element(img.data.begin(), img.data.end()));
}

// In-place separable Gaussian along axis `axis`, truncated and renormalised at the borders.
void blur_axis(std::vector<double>& v, const std::array<int, 3>& n, int axis, double sigma) {
  const int r = static_cast<int>(std::ceil(3.5 * sigma));
  std::vector<double> w(static_cast<std::size_t>(2 * r + 1));
  for (int t = -r; t <= r; ++t)
    w[static_cast<std::size_t>(t + r)] = std::exp(-0.5 * t * t / (sigma * sigma));
  const std::size_t stride = axis == 0   ? 1
                             : axis == 1 ? std::size_t(n[0])
                                         : std::size_t(n[0]) * n[1];
  const int len = n[axis];
  std::vector<double> line(static_cast<std::size_t>(len));
  const std::size_t lines = v.size() / static_cast<std::size_t>(len);
  for (std::size_t l = 0; l < lines; ++l) {
    // Line start: enumerate the other two indices.
    const std::size_t base = axis == 0   ? l * n[0]
                             : axis == 1 ? (l % n[0]) + (l / n[0]) * std::size_t(n[0]) * n[1]
                                         : l;
    for (int x = 0; x < len; ++x) line[static_cast<std::size_t>(x)] = v[base + stride * x];
    for (int x = 0; x < len; ++x) {
      double acc = 0, wsum = 0;
      for (int t = std::max(-r, -x); t <= std::min(r, len - 1 - x); ++t) {
        acc += w[static_cast<std::size_t>(t + r)] * line[static_cast<std::size_t>(x + t)];
        wsum += w[static_cast<std::size_t>(t + r)];
      }
      v[base + stride * x] = acc / wsum;
    }
  }
}

std::vector<double> blur(std::vector<double> v, const std::array<int, 3>& n, double sigma) {
  for (int axis = 0; axis < 3; ++axis)
    if (n[axis] > 1) blur_axis(v, n, axis, sigma);
  return v;
}

std::vector<double> product(const Image3& a, const Image3& b) {
  std::vector<double> out(a.size());
  for (std::size_t i = 0; i < out.size(); ++i)
    out[i] = static_cast<double>(a.data[i]) * static_cast<double>(b.data[i]);
  return out;
}

double gradient_component(const Image3& img, int i, int j, int k, int axis) {
  std::array<int, 3> lo{i, j, k}, hi{i, j, k};
  lo[axis] = std::max(0, lo[axis] - 1);
  hi[axis] = std::min(img.n[axis] - 1, hi[axis] + 1);
  if (hi[axis] == lo[axis]) return 0.0;
  const double diff = static_cast<double>(img.at(hi[0], hi[1], hi[2])) -
                      static_cast<double>(img.at(lo[0], lo[1], lo[2]));
  return diff / ((hi[axis] - lo[axis]) * img.spacing_mm[axis]);
}

}  // namespace

std::vector<unsigned char> object_mask(const Image3& ref, double fraction) {
  const double peak = max_of(ref);
  if (!(peak > 0))
    throw bad_input("compare: reference maximum " + std::to_string(peak) + " must be > 0");
  std::vector<unsigned char> mask(ref.size());
  for (std::size_t i = 0; i < mask.size(); ++i)
    mask[i] = static_cast<double>(ref.data[i]) > fraction * peak ? 1 : 0;
  return mask;
}

Image3 difference_image(const Image3& a, const Image3& b) {
  check_same_grid(a, b);
  Image3 out = a;
  for (std::size_t i = 0; i < out.data.size(); ++i) out.data[i] = std::abs(a.data[i] - b.data[i]);
  return out;
}

Image3 difference_display(const Image3& a, const Image3& ref) {
  Image3 out = difference_image(a, ref);
  const auto mask = object_mask(ref);
  const double scale = 0.25 * max_of(ref);
  for (std::size_t i = 0; i < out.data.size(); ++i)
    out.data[i] = mask[i]
                      ? static_cast<float>(std::min(1.0, static_cast<double>(out.data[i]) / scale))
                      : 0.0f;
  return out;
}

double nrmse(const Image3& a, const Image3& ref, const std::vector<unsigned char>& mask) {
  check_same_grid(a, ref);
  double num = 0, den = 0;
  for (std::size_t i = 0; i < ref.size(); ++i) {
    if (!mask[i]) continue;
    const double d = static_cast<double>(a.data[i]) - static_cast<double>(ref.data[i]);
    num += d * d;
    den += static_cast<double>(ref.data[i]) * static_cast<double>(ref.data[i]);
  }
  if (!(den > 0)) throw bad_input("compare: reference is zero inside the mask");
  return std::sqrt(num / den);
}

double ssim(const Image3& a, const Image3& ref, const std::vector<unsigned char>& mask,
            const SsimSettings& s) {
  check_same_grid(a, ref);
  if (!(s.sigma_voxels > 0)) throw bad_input("compare: ssim sigma_voxels must be > 0");
  const double L = max_of(ref);
  const double c1 = (s.k1 * L) * (s.k1 * L), c2 = (s.k2 * L) * (s.k2 * L);
  const std::vector<double> a_d(a.data.begin(), a.data.end()),
      r_d(ref.data.begin(), ref.data.end());
  const auto mu_a = blur(a_d, a.n, s.sigma_voxels), mu_r = blur(r_d, a.n, s.sigma_voxels);
  const auto aa = blur(product(a, a), a.n, s.sigma_voxels),
             rr = blur(product(ref, ref), a.n, s.sigma_voxels);
  const auto ar = blur(product(a, ref), a.n, s.sigma_voxels);
  double sum = 0;
  std::size_t count = 0;
  for (std::size_t i = 0; i < ref.size(); ++i) {
    if (!mask[i]) continue;
    const double va = aa[i] - mu_a[i] * mu_a[i], vr = rr[i] - mu_r[i] * mu_r[i],
                 cov = ar[i] - mu_a[i] * mu_r[i];
    sum += ((2 * mu_a[i] * mu_r[i] + c1) * (2 * cov + c2)) /
           ((mu_a[i] * mu_a[i] + mu_r[i] * mu_r[i] + c1) * (va + vr + c2));
    ++count;
  }
  if (count == 0) throw bad_input("compare: the object mask is empty");
  return sum / static_cast<double>(count);
}

double edge_strength(const Image3& img, const std::vector<unsigned char>& mask) {
  double sum = 0;
  std::size_t count = 0;
  for (int k = 0; k < img.n[2]; ++k)
    for (int j = 0; j < img.n[1]; ++j)
      for (int i = 0; i < img.n[0]; ++i) {
        if (!mask[img.index(i, j, k)]) continue;
        const double gx = gradient_component(img, i, j, k, 0),
                     gy = gradient_component(img, i, j, k, 1),
                     gz = gradient_component(img, i, j, k, 2);
        sum += std::sqrt(gx * gx + gy * gy + gz * gz);
        ++count;
      }
  return count ? sum / static_cast<double>(count) : 0.0;
}

ComparisonMetrics compare_images(const Image3& a, const Image3& ref, const SsimSettings& s) {
  check_same_grid(a, ref);
  const auto mask = object_mask(ref);
  ComparisonMetrics m;
  m.ref_max = max_of(ref);
  m.mask_voxels = static_cast<std::size_t>(std::count(mask.begin(), mask.end(), 1));
  m.nrmse = nrmse(a, ref, mask);
  m.ssim = ssim(a, ref, mask, s);
  m.edge_strength = edge_strength(a, mask);
  m.edge_strength_ref = edge_strength(ref, mask);
  return m;
}

}  // namespace pmc::recon
