#include "pmc/recon/panels.hpp"

#include <png.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>

#include "pmc/core/error.hpp"

namespace pmc::recon {
namespace {

// In-plane axes (right, up) for each slice normal, matching the header's table.
constexpr int kRight[3] = {1, 0, 0};
constexpr int kUp[3] = {2, 2, 1};

std::uint8_t grey(double v, double lo, double hi) {
  const double t = (v - lo) / (hi - lo);
  if (!(t > 0)) return 0;  // also NaN
  if (t >= 1) return 255;
  return std::uint8_t(std::lround(t * 255.0));
}

struct PngWriter {
  png_structp png = nullptr;
  png_infop info = nullptr;
  ~PngWriter() { png_destroy_write_struct(&png, &info); }
};

// libpng reports errors by longjmp; this file keeps no C++ objects with destructors live
// across the setjmp boundary other than the writer, which is plain data.
bool write_png_file(const Gray8& image, std::FILE* f) {
  PngWriter w;
  w.png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  if (!w.png) return false;
  w.info = png_create_info_struct(w.png);
  if (!w.info) return false;
  if (setjmp(png_jmpbuf(w.png))) return false;
  png_init_io(w.png, f);
  png_set_IHDR(w.png, w.info, png_uint_32(image.width), png_uint_32(image.height), 8,
               PNG_COLOR_TYPE_GRAY, PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT,
               PNG_FILTER_TYPE_DEFAULT);
  png_write_info(w.png, w.info);
  for (int y = 0; y < image.height; ++y)
    png_write_row(w.png, image.px.data() + std::size_t(y) * std::size_t(image.width));
  png_write_end(w.png, nullptr);
  return true;
}

}  // namespace

Gray8 render_slice(const Image3& img, int normal_axis, int index, double lo, double hi,
                   double pixel_mm) {
  if (normal_axis < 0 || normal_axis > 2)
    throw bad_input("render_slice: normal_axis=" + std::to_string(normal_axis) +
                    " must be 0, 1 or 2");
  if (index < 0 || index >= img.n[std::size_t(normal_axis)])
    throw bad_input("render_slice: index=" + std::to_string(index) + " outside 0.." +
                    std::to_string(img.n[std::size_t(normal_axis)] - 1));
  if (!(hi > lo)) throw bad_input("render_slice: window hi must be > lo");
  if (img.data.size() != img.size())
    throw internal_error("render_slice: image data size does not match its dimensions");
  const int ra = kRight[normal_axis], ua = kUp[normal_axis];
  if (!(pixel_mm > 0)) pixel_mm = std::min(img.spacing_mm[ra], img.spacing_mm[ua]);
  const double w_mm = img.n[std::size_t(ra)] * img.spacing_mm[ra],
               h_mm = img.n[std::size_t(ua)] * img.spacing_mm[ua];
  Gray8 out;
  out.width = std::max(1, int(std::lround(w_mm / pixel_mm)));
  out.height = std::max(1, int(std::lround(h_mm / pixel_mm)));
  if (double(out.width) * out.height > 1e8)
    throw bad_input("render_slice: pixel_mm too small for a panel");
  out.px.resize(std::size_t(out.width) * std::size_t(out.height));
  std::array<int, 3> v{};
  v[std::size_t(normal_axis)] = index;
  for (int y = 0; y < out.height; ++y) {
    const double up_mm = (out.height - 1 - y + 0.5) * h_mm / out.height;  // row 0 is the top
    v[std::size_t(ua)] = std::min(img.n[std::size_t(ua)] - 1, int(up_mm / img.spacing_mm[ua]));
    for (int x = 0; x < out.width; ++x) {
      v[std::size_t(ra)] = std::min(img.n[std::size_t(ra)] - 1,
                                    int((x + 0.5) * w_mm / out.width / img.spacing_mm[ra]));
      out.at(x, y) = grey(double(img.at(v[0], v[1], v[2])), lo, hi);
    }
  }
  return out;
}

Gray8 orthogonal_montage(const Image3& img, double lo, double hi) {
  double pixel_mm = img.spacing_mm.minCoeff();
  return tile({{render_slice(img, 2, img.n[2] / 2, lo, hi, pixel_mm),
                render_slice(img, 1, img.n[1] / 2, lo, hi, pixel_mm),
                render_slice(img, 0, img.n[0] / 2, lo, hi, pixel_mm)}});
}

Gray8 tile(const std::vector<std::vector<Gray8>>& rows, int gap_px, std::uint8_t background) {
  gap_px = std::max(0, gap_px);
  int width = 0, height = 0;
  for (const auto& row : rows) {
    int w = 0, h = 0;
    for (const auto& p : row) w += p.width + gap_px, h = std::max(h, p.height);
    width = std::max(width, w > 0 ? w - gap_px : 0);
    height += h + gap_px;
  }
  Gray8 out;
  out.width = std::max(1, width);
  out.height = std::max(1, height - gap_px);
  out.px.assign(std::size_t(out.width) * std::size_t(out.height), background);
  int y0 = 0;
  for (const auto& row : rows) {
    int x0 = 0, h = 0;
    for (const auto& p : row) {
      for (int y = 0; y < p.height; ++y)
        std::copy_n(p.px.data() + std::size_t(y) * std::size_t(p.width), p.width,
                    out.px.data() + std::size_t(y0 + y) * std::size_t(out.width) + std::size_t(x0));
      x0 += p.width + gap_px;
      h = std::max(h, p.height);
    }
    y0 += h + gap_px;
  }
  return out;
}

void write_png(const Gray8& image, const std::string& path) {
  if (image.width <= 0 || image.height <= 0 ||
      image.px.size() != std::size_t(image.width) * std::size_t(image.height))
    throw internal_error("write_png " + path + ": image size does not match its pixels");
  const std::string partial = path + ".partial";
  std::FILE* f = std::fopen(partial.c_str(), "wb");
  if (!f)
    throw bad_input("write_png: cannot create " + partial +
                    " for writing: " + std::strerror(errno));
  const bool ok = write_png_file(image, f);
  const bool closed = std::fclose(f) == 0;
  if (!ok || !closed) {
    std::remove(partial.c_str());
    throw runtime_failure("write_png: writing " + partial + " failed");
  }
  if (std::rename(partial.c_str(), path.c_str()) != 0) {
    const std::string why = std::strerror(errno);
    std::remove(partial.c_str());
    throw runtime_failure("write_png: cannot rename " + partial + " to " + path + ": " + why);
  }
}

void write_montage_png(const Image3& img, const std::string& path) {
  float hi = 0;
  for (float v : img.data)
    if (std::isfinite(v)) hi = std::max(hi, v);
  write_png(orthogonal_montage(img, 0.0, hi > 0 ? double(hi) : 1.0), path);
}

}  // namespace pmc::recon
