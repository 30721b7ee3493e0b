// Image panels: window mapping, on-screen orientation, aspect ratio by voxel size, PNG output.
#include <gtest/gtest.h>
#include <png.h>

#include <filesystem>

#include "pmc/core/error.hpp"
#include "pmc/recon/panels.hpp"
#include "recon_test_util.hpp"

using pmc::recon::Gray8;
using pmc::recon::Image3;
using pmc::recon::render_slice;

namespace {

// 8 x 6 x 4 voxels of 0.5 x 0.5 x 2 mm; value = i + 10 j + 100 k.
Image3 ramp() {
  Image3 img;
  img.n = {8, 6, 4};
  img.spacing_mm = {0.5, 0.5, 2.0};
  img.data.resize(img.size());
  for (int k = 0; k < 4; ++k)
    for (int j = 0; j < 6; ++j)
      for (int i = 0; i < 8; ++i) img.at(i, j, k) = float(i + 10 * j + 100 * k);
  return img;
}

Gray8 read_png(const std::string& path) {
  png_image im{};
  im.version = PNG_IMAGE_VERSION;
  EXPECT_NE(png_image_begin_read_from_file(&im, path.c_str()), 0) << path;
  im.format = PNG_FORMAT_GRAY;
  Gray8 g;
  g.width = int(im.width);
  g.height = int(im.height);
  g.px.resize(PNG_IMAGE_SIZE(im));
  EXPECT_NE(png_image_finish_read(&im, nullptr, g.px.data(), 0, nullptr), 0);
  return g;
}

}  // namespace

TEST(Panels, AxialSliceIsUpright) {
  const Image3 img = ramp();
  // Window [0, 255] on slice k = 0: grey = i + 10 j; i to the right, j upward.
  const Gray8 g = render_slice(img, 2, 0, 0.0, 255.0);
  ASSERT_EQ(g.width, 8);
  ASSERT_EQ(g.height, 6);
  EXPECT_EQ(g.at(0, 5), 0);   // bottom-left = voxel (0, 0)
  EXPECT_EQ(g.at(7, 5), 7);   // bottom-right = voxel (7, 0)
  EXPECT_EQ(g.at(0, 0), 50);  // top-left = voxel (0, 5)
}

TEST(Panels, AspectRatioFollowsVoxelSize) {
  const Image3 img = ramp();
  // Coronal (normal j): i across 8 x 0.5 mm = 4 mm, k up 4 x 2 mm = 8 mm -> 8 x 16 pixels.
  const Gray8 c = render_slice(img, 1, 2, 0.0, 1000.0);
  EXPECT_EQ(c.width, 8);
  EXPECT_EQ(c.height, 16);
  // Top rows show k = 3, bottom rows k = 0 (each voxel 4 pixels tall).
  EXPECT_EQ(c.at(0, 0), c.at(0, 3));
  EXPECT_GT(c.at(0, 0), c.at(0, 4));
  EXPECT_EQ(c.at(0, 15), 5);  // voxel (0, 2, 0) = 20 -> 20/1000 * 255
  EXPECT_EQ(c.at(0, 0), 82);  // voxel (0, 2, 3) = 320
  // Sagittal (normal i): j across 3 mm, k up 8 mm -> 6 x 16.
  const Gray8 s = render_slice(img, 0, 4, 0.0, 1000.0);
  EXPECT_EQ(s.width, 6);
  EXPECT_EQ(s.height, 16);
}

TEST(Panels, WindowClipsAndScales) {
  const Image3 img = ramp();
  // Window [100, 110] on slice k = 1: voxel (5, 0) = 105 -> mid grey; (0, 1) = 110 -> white.
  const Gray8 g = render_slice(img, 2, 1, 100.0, 110.0);
  EXPECT_EQ(g.at(5, 5), 128);
  EXPECT_EQ(g.at(0, 4), 255);
  EXPECT_EQ(g.at(0, 5), 0);
  EXPECT_THROW(render_slice(img, 2, 1, 5.0, 5.0), pmc::Error);
  EXPECT_THROW(render_slice(img, 3, 0, 0.0, 1.0), pmc::Error);
  EXPECT_THROW(render_slice(img, 2, 4, 0.0, 1.0), pmc::Error);
}

TEST(Panels, MontageAndTileWriteReadablePng) {
  pmc::test::TempDir dir;
  const Image3 img = ramp();
  const Gray8 m = pmc::recon::orthogonal_montage(img, 0.0, 400.0);
  // Axial 8x6, coronal 8x16, sagittal 6x16 at 0.5 mm pixels, 4-pixel gaps.
  EXPECT_EQ(m.width, 8 + 4 + 8 + 4 + 6);
  EXPECT_EQ(m.height, 16);
  const Gray8 grid = pmc::recon::tile({{m, m}, {m}}, 2, 7);
  EXPECT_EQ(grid.width, 2 * m.width + 2);
  EXPECT_EQ(grid.height, 2 * m.height + 2);
  EXPECT_EQ(grid.at(m.width, 0), 7);  // the gap
  pmc::recon::write_png(grid, dir.file("g.png"));
  EXPECT_FALSE(std::filesystem::exists(dir.file("g.png.partial")));
  const Gray8 back = read_png(dir.file("g.png"));
  EXPECT_EQ(back.width, grid.width);
  EXPECT_EQ(back.height, grid.height);
  EXPECT_EQ(back.px, grid.px);
  EXPECT_THROW(pmc::recon::write_png(grid, dir.file("no/dir/x.png")), pmc::Error);
  EXPECT_FALSE(std::filesystem::exists(dir.file("no/dir/x.png")));
}
