#pragma once
// Private to recon/src: the ITK half of register_images() and its robust-pass helper.
#include <array>
#include <vector>

#include "pmc/recon/register.hpp"

namespace pmc::recon::detail {

// Each level of the pyramid: smoothed by sigma_mm (axes with voxels > 4σ untouched), then every
// factors[d]-th voxel from voxel 0 (same origin, spacing × factor).
Image3 smooth_and_shrink(const Image3& img, double sigma_mm, const std::array<int, 3>& factors);
// Sets every voxel within margin_mm (per axis, box) of a set voxel of mask (on grid's voxels).
void dilate_mm(std::vector<unsigned char>& mask, const Image3& grid, double margin_mm);
// 1 within margin_mm (per axis, box) of a voxel > 10 % of the image's maximum.
std::vector<unsigned char> object_region(const Image3& fixed, double margin_mm);

// img / (its masked local mean): Gaussian sigma_mm evaluated on blocks of ~sigma/2, trilinear back
// onto img's grid; the mask is re-estimated on the result `passes` times, then the result is
// divided by its own local mean once more (register_flatten.cpp).
Image3 flatten_intensity(const Image3& img, double sigma_mm, int passes);

// Fills pose, iterations, final_metric, stop_condition (ITK; may throw pmc::Error runtime).
RegistrationResult register_itk(const Image3& fixed, const Image3& moving,
                                const RegistrationSettings& s);

}  // namespace pmc::recon::detail

namespace pmc::recon {
// 1 where the voxel is kept: |fixed − warped| ≤ cutoff·1.4826·MAD of the residuals inside the
// union of both objects (> 10 % of the fixed maximum), or ≤ floor × that maximum; 0 elsewhere
// inside the union; 1 outside.
std::vector<unsigned char> inlier_mask(const Image3& fixed, const Image3& warped, double cutoff,
                                       double floor);
}  // namespace pmc::recon
