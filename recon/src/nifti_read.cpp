// NIfTI-1 reader: any scalar datatype, either endianness, .nii or .nii.gz, sform before qform.
#include <zlib.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <memory>

#include "nifti_header.hpp"
#include "pmc/core/error.hpp"
#include "pmc/recon/nifti.hpp"

namespace pmc::recon {
namespace {

using detail::Nifti1Header;

// A voxel count beyond this is treated as a corrupt header rather than an image (8 GiB as float).
constexpr std::int64_t kMaxVoxels = std::int64_t(1) << 31;

struct GzCloser {
  void operator()(gzFile_s* f) const { gzclose(f); }
};
using GzPtr = std::unique_ptr<gzFile_s, GzCloser>;

[[noreturn]] void fail(const std::string& path, const std::string& what) {
  throw bad_input("read_nifti " + path + ": " + what);
}

// Reads exactly `bytes` or reports how far the file got.
void read_exact(gzFile f, void* dst, std::size_t bytes, const std::string& path, const char* what) {
  auto* p = static_cast<char*>(dst);
  std::size_t got = 0;
  while (got < bytes) {
    const std::size_t want = std::min<std::size_t>(bytes - got, 1u << 26);
    const int n = gzread(f, p + got, unsigned(want));
    if (n < 0) fail(path, std::string("corrupt compressed data while reading ") + what);
    if (n == 0)
      fail(path, std::string("truncated: ") + what + " needs " + std::to_string(bytes) +
                     " bytes, file ends after " + std::to_string(got));
    got += std::size_t(n);
  }
}

Nifti1Header read_header(gzFile f, const std::string& path, bool& swapped) {
  Nifti1Header h;
  read_exact(f, &h, sizeof h, path, "header");
  swapped = false;
  if (h.sizeof_hdr != 348) {
    detail::byteswap_header(h);
    swapped = true;
    if (h.sizeof_hdr != 348) fail(path, "sizeof_hdr is not 348: not a NIfTI-1 file");
  }
  if (std::memcmp(h.magic, "ni1", 4) == 0)
    fail(path, "magic 'ni1' (separate .hdr/.img pair) is not supported; use a single .nii");
  if (std::memcmp(h.magic, "n+1", 4) != 0) fail(path, "bad magic: expected 'n+1'");
  return h;
}

std::array<int, 3> checked_dims(const Nifti1Header& h, const std::string& path) {
  if (h.dim[0] < 1 || h.dim[0] > 7)
    fail(path, "dim[0]=" + std::to_string(h.dim[0]) + " must be 1..7");
  std::array<int, 3> n{1, 1, 1};
  std::int64_t total = 1;
  for (int a = 1; a <= h.dim[0]; ++a) {
    if (h.dim[a] <= 0)
      fail(path, "dim[" + std::to_string(a) + "]=" + std::to_string(h.dim[a]) + " must be > 0");
    if (a > 3 && h.dim[a] != 1)
      fail(path, "dim[" + std::to_string(a) + "]=" + std::to_string(h.dim[a]) +
                     ": only 3D scalar images are read");
    if (a <= 3) n[a - 1] = h.dim[a];
    total *= h.dim[a];
  }
  if (total > kMaxVoxels)
    fail(path, "dim gives " + std::to_string(total) + " voxels, more than 2^31");
  return n;
}

template <typename T>
void convert_as(const std::vector<unsigned char>& raw, bool swapped, double slope, double inter,
                std::vector<float>& out) {
  for (std::size_t i = 0; i < out.size(); ++i) {
    unsigned char b[sizeof(T)];
    std::memcpy(b, raw.data() + i * sizeof(T), sizeof(T));
    if (swapped)
      for (std::size_t k = 0; k < sizeof(T) / 2; ++k) std::swap(b[k], b[sizeof(T) - 1 - k]);
    T v;
    std::memcpy(&v, b, sizeof(T));
    out[i] = float(double(v) * slope + inter);
  }
}

void convert(const std::vector<unsigned char>& raw, const Nifti1Header& h, bool swapped,
             std::vector<float>& out) {
  const bool scaled =
      std::isfinite(h.scl_slope) && h.scl_slope != 0.0f && std::isfinite(h.scl_inter);
  const double slope = scaled ? double(h.scl_slope) : 1.0,
               inter = scaled ? double(h.scl_inter) : 0.0;
  switch (h.datatype) {
    case detail::kUint8:
      return convert_as<uint8_t>(raw, swapped, slope, inter, out);
    case detail::kInt8:
      return convert_as<int8_t>(raw, swapped, slope, inter, out);
    case detail::kInt16:
      return convert_as<int16_t>(raw, swapped, slope, inter, out);
    case detail::kUint16:
      return convert_as<uint16_t>(raw, swapped, slope, inter, out);
    case detail::kInt32:
      return convert_as<int32_t>(raw, swapped, slope, inter, out);
    case detail::kUint32:
      return convert_as<uint32_t>(raw, swapped, slope, inter, out);
    case detail::kFloat32:
      return convert_as<float>(raw, swapped, slope, inter, out);
    case detail::kFloat64:
      return convert_as<double>(raw, swapped, slope, inter, out);
    case detail::kInt64:
      return convert_as<int64_t>(raw, swapped, slope, inter, out);
    default:
      return convert_as<uint64_t>(raw, swapped, slope, inter, out);
  }
}

// Geometry: sform when its code is set, otherwise qform, otherwise NIfTI's method 1 (pixdim only).
void set_geometry(Image3& img, const Nifti1Header& h, const std::string& path) {
  Eigen::Matrix3d m;
  if (h.sform_code > 0) {
    const float* rows[3] = {h.srow_x, h.srow_y, h.srow_z};
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) m(r, c) = rows[r][c];
      img.origin_mm[r] = rows[r][3];
    }
  } else {
    Eigen::Matrix3d rot = Eigen::Matrix3d::Identity();
    if (h.qform_code > 0) {
      const double b = h.quatern_b, c = h.quatern_c, d = h.quatern_d;
      const double a = std::sqrt(std::max(0.0, 1.0 - (b * b + c * c + d * d)));
      rot = Eigen::Quaterniond(a, b, c, d).normalized().toRotationMatrix();  // (w, x, y, z)
      if (h.pixdim[0] < 0) rot.col(2) = -rot.col(2);
      img.origin_mm = {h.qoffset_x, h.qoffset_y, h.qoffset_z};
    }
    for (int c = 0; c < 3; ++c) {
      const double s = std::abs(h.pixdim[c + 1]);
      m.col(c) = rot.col(c) * ((s > 0 && std::isfinite(s)) ? s : 1.0);
    }
  }
  if (!m.allFinite() || !img.origin_mm.allFinite())
    fail(path, "sform/qform holds non-finite values");
  for (int c = 0; c < 3; ++c) {
    img.spacing_mm[c] = m.col(c).norm();
    if (!(img.spacing_mm[c] > 0))
      fail(path, "srow column " + std::to_string(c) + " is zero (degenerate sform)");
    img.direction.col(c) = m.col(c) / img.spacing_mm[c];
  }
}

}  // namespace

Image3 read_nifti(const std::string& path) {
  GzPtr f(gzopen(path.c_str(), "rb"));
  if (!f) throw bad_input("read_nifti: cannot open " + path + ": " + std::strerror(errno));
  bool swapped = false;
  const Nifti1Header h = read_header(f.get(), path, swapped);
  Image3 img;
  img.n = checked_dims(h, path);
  const int bytes = detail::nifti_type_bytes(h.datatype);
  if (bytes == 0)
    fail(path, "datatype=" + std::to_string(h.datatype) + " is not a supported scalar type");
  if (!(h.vox_offset >= 348.0f) || h.vox_offset > 1e9f)
    fail(path, "vox_offset=" + std::to_string(h.vox_offset) + " must be >= 348");
  std::vector<unsigned char> skip(std::size_t(h.vox_offset) - sizeof h);
  read_exact(f.get(), skip.data(), skip.size(), path, "extensions");
  // The buffer grows as data arrives, so a lying header cannot force a huge allocation.
  const std::size_t total = img.size() * std::size_t(bytes);
  std::vector<unsigned char> raw;
  const std::string voxel_what = "voxel data of " + std::to_string(total) + " bytes (chunk)";
  for (std::size_t done = 0; done < total;) {
    const std::size_t chunk = std::min<std::size_t>(total - done, std::size_t(64) << 20);
    raw.resize(done + chunk);
    read_exact(f.get(), raw.data() + done, chunk, path, voxel_what.c_str());
    done += chunk;
  }
  img.data.resize(img.size());
  convert(raw, h, swapped, img.data);
  set_geometry(img, h, path);
  return img;
}

}  // namespace pmc::recon
