// Intensity flattening before registration (no ITK): each image is divided by its own masked local
// mean, so that a smooth multiplicative field fixed in the scanner frame (receive-coil shading,
// B1+) no longer pulls the metric towards the identity. An isotropic Gaussian commutes with rigid
// motion, so the object's own structure is changed alike in both images and still moves with it.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <numeric>
#include <vector>

#include "register_internal.hpp"

namespace pmc::recon::detail {
namespace {

// Coarse grid of block means: coarse voxel I covers fine voxels [I·f, I·f + f − 1] per axis.
struct Blocks {
  std::array<int, 3> f{1, 1, 1};
  Image3 grid;  // spacing = fine spacing × f; origin unused (index space only)
};

Blocks block_grid(const Image3& img, double target_mm) {
  Blocks b;
  for (int d = 0; d < 3; ++d) {
    b.f[d] = std::max(1, static_cast<int>(std::floor(target_mm / img.spacing_mm[d])));
    b.grid.n[d] = (img.n[d] + b.f[d] - 1) / b.f[d];
    b.grid.spacing_mm[d] = img.spacing_mm[d] * b.f[d];
  }
  b.grid.data.assign(b.grid.size(), 0.0f);
  return b;
}

// Block means of values, written into b.grid.
void block_mean(Blocks& b, const Image3& img, const std::vector<float>& values) {
  std::vector<double> sum(b.grid.size(), 0.0);
  std::vector<int> count(b.grid.size(), 0);
  for (int k = 0; k < img.n[2]; ++k)
    for (int j = 0; j < img.n[1]; ++j)
      for (int i = 0; i < img.n[0]; ++i) {
        const std::size_t c = b.grid.index(i / b.f[0], j / b.f[1], k / b.f[2]);
        sum[c] += static_cast<double>(values[img.index(i, j, k)]);
        ++count[c];
      }
  for (std::size_t c = 0; c < sum.size(); ++c)
    b.grid.data[c] = static_cast<float>(sum[c] / std::max(1, count[c]));
}

// Trilinear lookup of the coarse grid at fine voxel (i, j, k): coarse centre I sits at fine
// index I·f + (f − 1)/2; clamped to the outermost centres.
double coarse_at(const Blocks& b, int i, int j, int k) {
  const int ijk[3] = {i, j, k};
  int i0[3];
  double w[3];
  for (int d = 0; d < 3; ++d) {
    const int n = b.grid.n[d];
    const double x =
        std::clamp((ijk[d] - 0.5 * (b.f[d] - 1)) / b.f[d], 0.0, static_cast<double>(n - 1));
    i0[d] = std::min(static_cast<int>(x), std::max(0, n - 2));
    w[d] = n > 1 ? x - i0[d] : 0.0;
  }
  double acc = 0;
  for (int c = 0; c < 8; ++c) {
    const int o[3] = {c & 1, (c >> 1) & 1, (c >> 2) & 1};
    double wc = 1;
    for (int d = 0; d < 3; ++d) wc *= o[d] ? w[d] : 1 - w[d];
    if (wc == 0) continue;
    acc += wc * static_cast<double>(b.grid.at(i0[0] + o[0], i0[1] + o[1], i0[2] + o[2]));
  }
  return acc;
}

// out = img / L, L = G_σ∗(mask·img) / G_σ∗mask. Far from the mask L falls back to the object's
// global mean (weight kEps), so the background stays dim instead of being divided by ~0.
void divide_by_local_mean(const Image3& img, const std::vector<float>& mask, double sigma_mm,
                          Image3& out) {
  constexpr double kEps = 0.01;
  std::vector<float> masked(img.size());
  double total = 0, count = 0;
  for (std::size_t v = 0; v < img.size(); ++v) {
    masked[v] = img.data[v] * mask[v];
    total += static_cast<double>(masked[v]);
    count += static_cast<double>(mask[v]);
  }
  const double global = count > 0 ? total / count : 1.0;
  Blocks num = block_grid(img, 0.5 * sigma_mm), den = num;
  block_mean(num, img, masked);
  block_mean(den, img, mask);
  num.grid = smooth_and_shrink(num.grid, sigma_mm, {1, 1, 1});
  den.grid = smooth_and_shrink(den.grid, sigma_mm, {1, 1, 1});
  for (int k = 0; k < img.n[2]; ++k)
    for (int j = 0; j < img.n[1]; ++j)
      for (int i = 0; i < img.n[0]; ++i) {
        const double local =
            (coarse_at(num, i, j, k) + kEps * global) / (coarse_at(den, i, j, k) + kEps);
        const std::size_t v = img.index(i, j, k);
        out.data[v] = static_cast<float>(static_cast<double>(img.data[v]) / local);
      }
}

}  // namespace

Image3 flatten_intensity(const Image3& img, double sigma_mm, int passes) {
  const float peak = *std::max_element(img.data.begin(), img.data.end());
  std::vector<float> mask(img.size());
  for (std::size_t v = 0; v < img.size(); ++v) mask[v] = img.data[v] > 0.1f * peak ? 1.0f : 0.0f;
  Image3 out = img;
  for (int pass = 0; pass < passes; ++pass) {
    divide_by_local_mean(img, mask, sigma_mm, out);
    // The object is ~1 after flattening, whatever the shading: its dim parts join the mask. A soft
    // ramp (0 below 0.25, 1 above 0.75) rather than a cut at 0.5: a binary mask's edge is quantised
    // on the scanner's voxel grid, a scanner-fixed pattern of its own (measured: 0.08 → 0.07° on
    // the effects-off tests, Table I test 2 0.18 → 0.15° short of the truth).
    for (std::size_t v = 0; v < img.size(); ++v)
      mask[v] = std::clamp((out.data[v] - 0.25f) / 0.5f, 0.0f, 1.0f);
  }
  // What is left of the field is its variation within σ, b = B/(G∗B); dividing the result by its
  // own local mean once more takes out most of that (measured, Table I test 2: 0.15 → 0.09° short
  // of the truth, axis 0.85 → 0.52°; a third division no longer helps and costs the effects-off
  // tests accuracy: 0.089 → 0.098° on the 0.1° case).
  const Image3 once = out;
  divide_by_local_mean(once, mask, sigma_mm, out);
  return out;
}

}  // namespace pmc::recon::detail
