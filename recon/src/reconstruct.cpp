#include "pmc/recon/reconstruct.hpp"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <numbers>

#include "fft_plan.hpp"
#include "pmc/core/error.hpp"

namespace pmc::recon {
namespace {

using cf = std::complex<float>;

// The centred DFT Σ_n s_n e^{i2π(n−c)(i−c)/N}, c = ⌊N/2⌋, equals
// e^{i2πc²/N} · e^{−i2πci/N} · FFT⁻¹[s_n e^{−i2πcn/N}]_i: these are the per-index factors
// (for even N they are (−1)^n, (−1)^i and (−1)^{N/2}).
std::vector<cf> centring_phase(int n) {
  const long c = n / 2;
  std::vector<cf> f(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    const double turns = double((c * i) % n) / n;  // reduce first: exact ±1 for even n
    f[std::size_t(i)] = cf(std::polar(1.0, -2.0 * std::numbers::pi * turns));
  }
  return f;
}

cf global_phase(int n) {
  const long c = n / 2;
  return cf(std::polar(1.0, 2.0 * std::numbers::pi * double((c * c) % n) / n));
}

struct Centring {
  std::vector<cf> ro, y, z;
  cf global;
  explicit Centring(const KSpace& ks)
      : ro(centring_phase(ks.nro)),
        y(centring_phase(ks.ny)),
        z(centring_phase(ks.nz)),
        global(global_phase(ks.nro) * global_phase(ks.ny) * global_phase(ks.nz)) {}
};

double image_scale(const KSpace& ks) {
  const Eigen::Vector3d d = ks.voxel_mm();
  return 1.0 / (double(ks.nro) * ks.ny * ks.nz * d.x() * d.y() * d.z());
}

// Grid rows (p·ny + j) that no line fills: only these need zeros before each coil (zeroing the
// whole 30 MB grid per coil was 7 % of a fig9 recon).
std::vector<std::size_t> empty_rows(const KSpace& ks) {
  std::vector<char> filled(std::size_t(ks.ny) * std::size_t(ks.nz), 0);
  for (const auto& line : ks.lines)
    filled[std::size_t(line.step2) * std::size_t(ks.ny) + std::size_t(line.step1)] = 1;
  std::vector<std::size_t> rows;
  for (std::size_t r = 0; r < filled.size(); ++r)
    if (!filled[r]) rows.push_back(r);
  return rows;
}

// Fills the plan's buffer (layout [p][j][n]) with coil c's lines, pre-modulated.
void place_coil(const KSpace& ks, int coil, const Centring& cz,
                const std::vector<std::size_t>& empty, detail::Ifft3Plan& plan) {
  cf* grid = plan.buffer();
  const std::size_t nro = std::size_t(ks.nro);
  for (std::size_t r : empty) std::fill(grid + r * nro, grid + (r + 1) * nro, cf(0));
  for (std::size_t l = 0; l < ks.lines.size(); ++l) {
    const KSpaceLine& line = ks.lines[l];
    const cf line_phase = cz.y[std::size_t(line.step1)] * cz.z[std::size_t(line.step2)];
    cf* dst = grid + (std::size_t(line.step2) * std::size_t(ks.ny) + std::size_t(line.step1)) * nro;
    const cf* src = ks.line_data(l, coil);
    for (std::size_t n = 0; n < nro; ++n) dst[n] = src[n] * (cz.ro[n] * line_phase);
  }
}

std::shared_ptr<detail::Ifft3Plan> plan_for(const KSpace& ks) {
  return detail::cached_ifft3({ks.nz, ks.ny, ks.nro, ks.nx});
}

int readout_offset(const KSpace& ks) { return ks.nro / 2 - ks.nx / 2; }

}  // namespace

Image3 recon_geometry(const KSpace& ks) {
  validate_kspace(ks, "recon");
  if (ks.lines.empty()) throw bad_input("recon: k-space holds no lines");
  const auto ref = std::min_element(
      ks.lines.begin(), ks.lines.end(),
      [](const auto& a, const auto& b) { return a.scan_counter < b.scan_counter; });
  Image3 img;
  img.n = {ks.nx, ks.ny, ks.nz};
  img.spacing_mm = ks.voxel_mm();
  img.direction.col(0) = ref->read_dir_s;
  img.direction.col(1) = ref->phase_dir_s;
  img.direction.col(2) = ref->slice_dir_s;
  if (std::abs(img.direction.determinant()) < 1e-3)
    throw bad_input("recon: read/phase/slice directions of the reference line are degenerate");
  const Eigen::Vector3d centre_index =
      Eigen::Vector3i(ks.nx / 2, ks.ny / 2, ks.nz / 2).cast<double>();
  img.origin_mm = ref->position_mm_s - img.direction * img.spacing_mm.cwiseProduct(centre_index);
  return img;
}

std::vector<ComplexImage3> reconstruct_coils(const KSpace& ks) {
  const Image3 geo = recon_geometry(ks);
  const Centring cz(ks);
  const float scale = float(image_scale(ks));
  auto plan = plan_for(ks);
  std::lock_guard<std::mutex> lock(plan->mutex());
  std::vector<ComplexImage3> out(std::size_t(ks.ncoils));
  const int off = readout_offset(ks);
  const std::vector<std::size_t> empty = empty_rows(ks);
  for (int c = 0; c < ks.ncoils; ++c) {
    place_coil(ks, c, cz, empty, *plan);
    plan->execute();
    ComplexImage3& im = out[std::size_t(c)];
    im.n = geo.n;
    im.spacing_mm = geo.spacing_mm;
    im.origin_mm = geo.origin_mm;
    im.direction = geo.direction;
    im.data.resize(geo.size());
    const cf* g = plan->buffer();
    for (int k = 0; k < ks.nz; ++k)
      for (int j = 0; j < ks.ny; ++j) {
        const cf post = cz.global * cz.y[std::size_t(j)] * cz.z[std::size_t(k)] * scale;
        const cf* row =
            g + (std::size_t(k) * std::size_t(ks.ny) + std::size_t(j)) * std::size_t(ks.nro) + off;
        for (int i = 0; i < ks.nx; ++i)
          im.data[im.index(i, j, k)] = row[i] * (cz.ro[std::size_t(i + off)] * post);
      }
  }
  return out;
}

Image3 reconstruct_sos(const KSpace& ks) {
  Image3 img = recon_geometry(ks);
  const Centring cz(ks);
  auto plan = plan_for(ks);
  std::lock_guard<std::mutex> lock(plan->mutex());
  std::vector<float> sum(img.size(), 0.0f);
  const int off = readout_offset(ks);
  const std::vector<std::size_t> empty = empty_rows(ks);
  for (int c = 0; c < ks.ncoils; ++c) {
    place_coil(ks, c, cz, empty, *plan);
    plan->execute();
    // The post-modulation has unit modulus, so the magnitude needs none of it.
    const cf* g = plan->buffer();
    float* s = sum.data();
    for (std::size_t line = 0; line < std::size_t(ks.ny) * std::size_t(ks.nz); ++line) {
      const cf* row = g + line * std::size_t(ks.nro) + off;
      float* dst = s + line * std::size_t(ks.nx);
      for (int i = 0; i < ks.nx; ++i) dst[i] += std::norm(row[i]);
    }
  }
  const float scale = float(image_scale(ks));
  img.data.resize(img.size());
  for (std::size_t v = 0; v < sum.size(); ++v) img.data[v] = std::sqrt(sum[v]) * scale;
  return img;
}

Coverage coverage(const KSpace& ks) {
  std::vector<unsigned> hits(std::size_t(ks.ny) * std::size_t(ks.nz), 0);
  for (const auto& line : ks.lines)
    ++hits[std::size_t(line.step2) * std::size_t(ks.ny) + std::size_t(line.step1)];
  Coverage c;
  for (unsigned h : hits) {
    if (h == 0) ++c.missing;
    if (h > 1) c.duplicates += h - 1;
  }
  return c;
}

void measure_fft_plan(const KSpace& ks) {
  validate_kspace(ks, "measure_fft_plan");
  detail::measure_ifft3({ks.nz, ks.ny, ks.nro, ks.nx});
}

}  // namespace pmc::recon
