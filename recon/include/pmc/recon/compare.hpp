#pragma once
// Image comparison against a reference (Fig 8–9, Table I): object mask, difference images, NRMSE,
// 3D SSIM and average edge strength. a and ref must share the voxel grid (size and spacing);
// register first when they do not.
#include <cstddef>
#include <vector>

#include "pmc/recon/image.hpp"

namespace pmc::recon {

// 1 where ref > fraction × max(ref). Throws pmc::Error (bad input) when max(ref) ≤ 0.
std::vector<unsigned char> object_mask(const Image3& ref, double fraction = 0.1);

// |a − b| everywhere, on a's grid.
Image3 difference_image(const Image3& a, const Image3& b);

// Fig 8's display: |a − ref| inside the object mask of ref (0 outside), divided by 25 % of the
// reference maximum and clipped to [0, 1] — 1 means "≥ 25 % of the reference maximum".
Image3 difference_display(const Image3& a, const Image3& ref);

struct SsimSettings {
  double sigma_voxels = 1.5;  // Gaussian window, per axis in voxels, truncated at ±ceil(3.5σ)
  double k1 = 0.01;
  double k2 = 0.03;
};

struct ComparisonMetrics {
  double nrmse = 0;              // ‖a − ref‖₂ / ‖ref‖₂ over the mask
  double ssim = 0;               // mean of the local 3D SSIM map over the mask, L = max(ref)
  double edge_strength = 0;      // mean |∇a| over the mask, intensity per mm
  double edge_strength_ref = 0;  // mean |∇ref| over the mask
  std::size_t mask_voxels = 0;
  double ref_max = 0;
};

// Throws pmc::Error (bad input) naming the mismatch when the grids differ or ref is empty.
ComparisonMetrics compare_images(const Image3& a, const Image3& ref, const SsimSettings& ssim = {});

double nrmse(const Image3& a, const Image3& ref, const std::vector<unsigned char>& mask);
double ssim(const Image3& a, const Image3& ref, const std::vector<unsigned char>& mask,
            const SsimSettings& s = {});
// Mean gradient magnitude (central differences, one-sided at the borders, per mm) over mask.
double edge_strength(const Image3& img, const std::vector<unsigned char>& mask);

}  // namespace pmc::recon
