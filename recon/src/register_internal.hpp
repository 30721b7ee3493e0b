#pragma once
// Private to recon/src: the ITK half of register_images() and its robust-pass helper.
#include <vector>

#include "pmc/recon/register.hpp"

namespace pmc::recon::detail {

// Fills pose, iterations, final_metric, stop_condition (ITK; may throw pmc::Error runtime).
RegistrationResult register_itk(const Image3& fixed, const Image3& moving, const RegistrationSettings& s);

}  // namespace pmc::recon::detail

namespace pmc::recon {
// 1 where the voxel is kept: |fixed − warped| ≤ cutoff·1.4826·MAD of the residuals inside the
// union of both objects (> 10 % of the fixed maximum), or ≤ floor × that maximum; 0 elsewhere
// inside the union; 1 outside.
std::vector<unsigned char> inlier_mask(const Image3& fixed, const Image3& warped, double cutoff, double floor);
}  // namespace pmc::recon
