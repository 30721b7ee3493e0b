#pragma once
// NIfTI-1 (.nii or .nii.gz) float32 images whose world (sform/qform, RAS) is the scanner frame S.
#include <string>

#include "pmc/recon/image.hpp"

namespace pmc::recon {

// Writes img to path (gzip when it ends in .gz) via path + ".partial", renamed when complete.
// Throws pmc::Error naming the path: bad input when the file cannot be created (no such
// directory, no permission: the caller's choice of path), runtime when writing it fails.
void write_nifti(const Image3& img, const std::string& path);
// Reads any NIfTI-1 scalar image (int/float datatypes, scl_slope applied) as float, with its
// sform (or qform) geometry. Throws pmc::Error (bad input) naming the file and field on bad files.
Image3 read_nifti(const std::string& path);

}  // namespace pmc::recon
