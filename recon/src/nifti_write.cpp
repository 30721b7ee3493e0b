// NIfTI-1 writer: float32, sform = qform = scanner frame (NIfTI world RAS = S), mm.
#include <zlib.h>

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>

#include "nifti_header.hpp"
#include "pmc/core/error.hpp"
#include "pmc/recon/nifti.hpp"

namespace pmc::recon {
namespace {

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

void validate_image(const Image3& img, const std::string& path) {
  for (int a = 0; a < 3; ++a) {
    if (img.n[a] <= 0 || img.n[a] > std::numeric_limits<int16_t>::max())
      throw bad_input("write_nifti " + path + ": n[" + std::to_string(a) +
                      "]=" + std::to_string(img.n[a]) + " must be in 1..32767");
    if (!(img.spacing_mm[a] > 0) || !std::isfinite(img.spacing_mm[a]))
      throw bad_input("write_nifti " + path + ": spacing_mm[" + std::to_string(a) +
                      "] must be finite and > 0");
  }
  if (img.data.size() != img.size())
    throw internal_error("write_nifti " + path + ": data has " + std::to_string(img.data.size()) +
                         " values, expected " + std::to_string(img.size()));
  if (!img.direction.allFinite() || !img.origin_mm.allFinite() ||
      std::abs(img.direction.determinant()) < 1e-6)
    throw bad_input("write_nifti " + path + ": direction/origin must be finite and non-singular");
}

// NIfTI's qform holds a proper rotation plus qfac = ±1 for the sign of the third axis.
void set_qform(detail::Nifti1Header& h, const Image3& img) {
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(img.direction, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d r = svd.matrixU() * svd.matrixV().transpose();  // nearest orthogonal matrix
  float qfac = 1.0f;
  if (r.determinant() < 0) {
    qfac = -1.0f;
    r.col(2) = -r.col(2);
  }
  Eigen::Quaterniond q(r);  // Eigen stores xyzw; we read w/x/y/z by name
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  h.quatern_b = float(q.x());
  h.quatern_c = float(q.y());
  h.quatern_d = float(q.z());
  h.pixdim[0] = qfac;
  h.qoffset_x = float(img.origin_mm.x());
  h.qoffset_y = float(img.origin_mm.y());
  h.qoffset_z = float(img.origin_mm.z());
}

detail::Nifti1Header make_header(const Image3& img) {
  detail::Nifti1Header h;
  std::memset(&h, 0, sizeof h);
  h.sizeof_hdr = 348;
  h.dim[0] = 3;
  for (int a = 0; a < 3; ++a) h.dim[a + 1] = int16_t(img.n[a]);
  for (int a = 4; a < 8; ++a) h.dim[a] = 1;
  h.datatype = detail::kFloat32;
  h.bitpix = 32;
  for (int a = 0; a < 3; ++a) h.pixdim[a + 1] = float(img.spacing_mm[a]);
  for (int a = 4; a < 8; ++a) h.pixdim[a] = 1.0f;
  h.vox_offset = 352.0f;
  h.scl_slope = 1.0f;
  h.xyzt_units = 2 | 8;  // mm, s
  std::snprintf(h.descrip, sizeof h.descrip, "pmcsim scanner-frame image");
  h.qform_code = 1;  // scanner-based anatomical coordinates
  h.sform_code = 1;
  set_qform(h, img);
  float* rows[3] = {h.srow_x, h.srow_y, h.srow_z};
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) rows[r][c] = float(img.direction(r, c) * img.spacing_mm[c]);
    rows[r][3] = float(img.origin_mm[r]);
  }
  std::memcpy(h.magic, "n+1", 4);
  return h;
}

bool write_all(gzFile f, const void* data, std::size_t bytes) {
  const auto* p = static_cast<const char*>(data);
  constexpr std::size_t kChunk = 1u << 28;
  while (bytes > 0) {
    const std::size_t n = bytes < kChunk ? bytes : kChunk;
    if (gzwrite(f, p, unsigned(n)) != int(n)) return false;
    p += n;
    bytes -= n;
  }
  return true;
}

}  // namespace

void write_nifti(const Image3& img, const std::string& path) {
  validate_image(img, path);
  const detail::Nifti1Header h = make_header(img);
  const std::string partial = path + ".partial";
  // "T" writes a plain file through the same zlib calls when the name asks for no compression.
  gzFile f = gzopen(partial.c_str(), ends_with(path, ".gz") ? "wb6" : "wbT");
  // An output path that cannot be created is the caller's input error; a failure while writing is
  // not.
  if (!f)
    throw bad_input("write_nifti: cannot create " + partial +
                    " for writing: " + std::strerror(errno));
  const char extender[4] = {0, 0, 0, 0};
  bool ok = write_all(f, &h, sizeof h) && write_all(f, extender, sizeof extender) &&
            write_all(f, img.data.data(), img.data.size() * sizeof(float));
  ok = (gzclose(f) == Z_OK) && ok;
  if (!ok) {
    std::remove(partial.c_str());
    throw runtime_failure("write_nifti: writing " + partial + " failed (disk full or I/O error)");
  }
  if (std::rename(partial.c_str(), path.c_str()) != 0) {
    const std::string why = std::strerror(errno);
    std::remove(partial.c_str());
    throw runtime_failure("write_nifti: cannot rename " + partial + " to " + path + ": " + why);
  }
}

}  // namespace pmc::recon
