#pragma once
// Greyscale image panels (PNG via libpng): slices of an Image3 at a display window [lo, hi],
// resampled to square pixels so that the aspect ratio follows the voxel size.
//
// Slice orientation on screen (voxel axes i, j, k of the image):
//   normal k (axial):    i to the right, j upward
//   normal j (coronal):  i to the right, k upward
//   normal i (sagittal): j to the right, k upward
#include <cstdint>
#include <string>
#include <vector>

#include "pmc/recon/image.hpp"

namespace pmc::recon {

struct Gray8 {
  int width = 0, height = 0;
  std::vector<std::uint8_t> px;  // row-major, row 0 at the top
  std::uint8_t& at(int x, int y) {
    return px[std::size_t(y) * std::size_t(width) + std::size_t(x)];
  }
  std::uint8_t at(int x, int y) const {
    return px[std::size_t(y) * std::size_t(width) + std::size_t(x)];
  }
};

// The slice `index` across voxel axis `normal_axis` (0, 1 or 2), values mapped linearly from
// [lo, hi] to 0..255 and clipped. pixel_mm is the panel's pixel size (<= 0: the smallest
// in-plane voxel spacing). Nearest-neighbour resampling. Throws pmc::Error on bad arguments.
Gray8 render_slice(const Image3& img, int normal_axis, int index, double lo, double hi,
                   double pixel_mm = 0);

// The three orthogonal mid-slices (axial, coronal, sagittal) side by side, window [lo, hi].
Gray8 orthogonal_montage(const Image3& img, double lo, double hi);

// Panels tiled in rows (rows[r][c]), top-aligned, `gap_px` of `background` between them.
Gray8 tile(const std::vector<std::vector<Gray8>>& rows, int gap_px = 4,
           std::uint8_t background = 0);

// Writes an 8-bit greyscale PNG via path + ".partial", renamed when complete.
void write_png(const Gray8& image, const std::string& path);

// orthogonal_montage at window [0, max of img] written to path.
void write_montage_png(const Image3& img, const std::string& path);

}  // namespace pmc::recon
