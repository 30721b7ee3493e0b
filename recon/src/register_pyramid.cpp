// The registration's image pyramid and object region, on Image3 (scanner frame; no ITK): a level is
// the image smoothed and subsampled once, so the metric interpolates into a small image instead of
// a smoothed full-resolution one, and visits only voxels near the object.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

#include "register_internal.hpp"

namespace pmc::recon::detail {
namespace {

// Calls f(first, stride) for every line of img along axis d: voxels first + m·stride, m < n[d].
template <class F>
void for_each_line(const std::array<int, 3>& n, int d, F&& f) {
  const std::size_t strides[3] = {1, std::size_t(n[0]), std::size_t(n[0]) * std::size_t(n[1])};
  const int a = d == 0 ? 1 : 0, b = d == 2 ? 1 : 2;  // the two other axes
  for (int v = 0; v < n[b]; ++v)
    for (int u = 0; u < n[a]; ++u)
      f(std::size_t(u) * strides[a] + std::size_t(v) * strides[b], strides[d]);
}

// 1D Gaussian along axis d, truncated at 3σ and renormalised where it leaves the volume.
void gaussian_pass(Image3& img, int d, double sigma_vox) {
  const int radius = static_cast<int>(std::ceil(3.0 * sigma_vox));
  std::vector<double> w(std::size_t(2 * radius + 1));
  for (int t = -radius; t <= radius; ++t)
    w[std::size_t(t + radius)] = std::exp(-0.5 * t * t / (sigma_vox * sigma_vox));
  const int len = img.n[d];
  std::vector<float> line(static_cast<std::size_t>(len));
  for_each_line(img.n, d, [&](std::size_t first, std::size_t stride) {
    for (int m = 0; m < len; ++m) line[std::size_t(m)] = img.data[first + std::size_t(m) * stride];
    for (int m = 0; m < len; ++m) {
      double acc = 0, norm = 0;
      for (int t = std::max(-radius, -m); t <= std::min(radius, len - 1 - m); ++t) {
        acc += w[std::size_t(t + radius)] * static_cast<double>(line[std::size_t(m + t)]);
        norm += w[std::size_t(t + radius)];
      }
      img.data[first + std::size_t(m) * stride] = static_cast<float>(acc / norm);
    }
  });
}

// Sets every voxel within r voxels (along axis d) of a set voxel.
void dilate_pass(std::vector<unsigned char>& mask, const std::array<int, 3>& n, int d, int r) {
  const int len = n[d];
  std::vector<int> near(static_cast<std::size_t>(len));
  for_each_line(n, d, [&](std::size_t first, std::size_t stride) {
    int last = -(r + 1) - 1;
    for (int m = 0; m < len; ++m) {  // distance to the nearest set voxel before or at m
      if (mask[first + std::size_t(m) * stride]) last = m;
      near[std::size_t(m)] = m - last;
    }
    last = len + r + 1;
    for (int m = len - 1; m >= 0; --m) {
      if (mask[first + std::size_t(m) * stride]) last = m;
      if (std::min(near[std::size_t(m)], last - m) <= r) mask[first + std::size_t(m) * stride] = 1;
    }
  });
}

}  // namespace

Image3 smooth_and_shrink(const Image3& img, double sigma_mm, const std::array<int, 3>& factors) {
  Image3 smooth = img;
  for (int d = 0; d < 3; ++d) {
    // Below a quarter voxel the kernel is ~[0, 1, 0]: the unshrunk 4 mm axis is left alone.
    const double sigma_vox = sigma_mm / img.spacing_mm[d];
    if (sigma_vox >= 0.25) gaussian_pass(smooth, d, sigma_vox);
  }
  if (factors == std::array<int, 3>{1, 1, 1}) return smooth;
  Image3 out;
  for (int d = 0; d < 3; ++d) {
    out.n[d] = (img.n[d] + factors[d] - 1) / factors[d];
    out.spacing_mm[d] = img.spacing_mm[d] * factors[d];
  }
  out.origin_mm = img.origin_mm;  // voxel 0 stays voxel 0: both images shrink alike
  out.direction = img.direction;
  out.data.resize(out.size());
  for (int k = 0; k < out.n[2]; ++k)
    for (int j = 0; j < out.n[1]; ++j)
      for (int i = 0; i < out.n[0]; ++i)
        out.at(i, j, k) = smooth.at(i * factors[0], j * factors[1], k * factors[2]);
  return out;
}

void dilate_mm(std::vector<unsigned char>& mask, const Image3& grid, double margin_mm) {
  for (int d = 0; d < 3; ++d) {
    const int r = static_cast<int>(std::lround(margin_mm / grid.spacing_mm[d]));
    if (r > 0) dilate_pass(mask, grid.n, d, r);
  }
}

std::vector<unsigned char> object_region(const Image3& fixed, double margin_mm) {
  const float peak = *std::max_element(fixed.data.begin(), fixed.data.end());
  std::vector<unsigned char> mask(fixed.size());
  for (std::size_t v = 0; v < fixed.size(); ++v) mask[v] = fixed.data[v] > 0.1f * peak ? 1 : 0;
  dilate_mm(mask, fixed, margin_mm);
  return mask;
}

}  // namespace pmc::recon::detail
