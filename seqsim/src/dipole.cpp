// Susceptibility field maps. The object sits in air on a padded grid (1.5× per axis, so the
// periodic FFT sees surrounding air instead of its own images nearby); D_ij = IFFT[(δ_ij/3 − k_i
// k_j/|k|²)·FFT[χ]]. The k = 0 term is set to zero: a uniform field offset is taken out by the
// centre-frequency adjustment at the reference pose anyway (FineObject::df_ref_hz).
#include <fftw3.h>

#include <algorithm>
#include <cmath>
#include <complex>

#include "parallel.hpp"
#include "pmc/core/error.hpp"
#include "pmc/core/fftw.hpp"
#include "pmc/core/huge_pages.hpp"
#include "pmc/seqsim/fine_object.hpp"

namespace pmc::seqsim {
namespace {

int even_fft_size(int n) {
  for (int m = n + (n & 1);; m += 2) {
    int r = m;
    for (int f : {2, 3, 5})
      while (r % f == 0) r /= f;
    if (r == 1) return m;
  }
}

// On transparent huge pages (pmc/core/huge_pages.hpp; aligned for FFTW): the two ~90 MB buffers
// of a fig9 grid cost ≈ 0.2 s of page faults on 4 KiB pages (docs/performance.md).
struct FftwBuffer {
  explicit FftwBuffer(size_t n)
      : p(static_cast<std::complex<float>*>(
            core::try_allocate_huge(n * sizeof(std::complex<float>)))) {
    if (!p) throw runtime_failure("dipole maps: out of memory");
  }
  ~FftwBuffer() { core::free_huge(p); }
  FftwBuffer(const FftwBuffer&) = delete;
  FftwBuffer& operator=(const FftwBuffer&) = delete;
  std::complex<float>* p = nullptr;
};

std::vector<float> label_chi(const phantoms::Phantom& phantom, const phantoms::Grid3& g,
                             const std::vector<double>& chi) {
  const std::vector<int> lab = phantoms::rasterize_labels(phantom, g);
  std::vector<float> out(lab.size(), 0.0f);
  for (size_t v = 0; v < lab.size(); ++v) out[v] = float(chi[size_t(lab[v])]);
  return out;
}

}  // namespace

std::array<std::vector<float>, 6> dipole_maps(const phantoms::Phantom& phantom,
                                              const phantoms::Grid3& grid, int threads) {
  std::array<int, 3> np{};
  for (int a = 0; a < 3; ++a)
    np[size_t(a)] = even_fft_size(int(std::ceil(1.5 * grid.n[size_t(a)])));
  const phantoms::Grid3 padded =
      phantoms::Grid3::centred(np, grid.spacing_mm, grid.centre_voxel_mm());
  std::vector<double> chi_values;
  for (const auto& t : phantom.tissues) chi_values.push_back(t.chi_ppm);
  threads = std::max(1, threads);
  // Additive phantoms have no meaningful sum of susceptibilities: take the label's.
  const std::vector<float> chi = phantom.additive
                                     ? label_chi(phantom, padded, chi_values)
                                     : phantoms::rasterize(phantom, padded, chi_values, 2, false);
  const size_t total = padded.size();
  FftwBuffer chi_k(total), work(total);
  for (size_t v = 0; v < total; ++v) chi_k.p[v] = chi[v];
  // On FFTW's threads (the 3D transforms of a padded fig9 grid were 1.8 s of a scan's serial
  // set-up on one thread).
  auto* chi_c = reinterpret_cast<fftwf_complex*>(chi_k.p);
  auto* work_c = reinterpret_cast<fftwf_complex*>(work.p);
  const core::fftw::Plan fwd = core::fftw::make_plan(threads, [&] {
    return fftwf_plan_dft_3d(np[2], np[1], np[0], chi_c, chi_c, FFTW_FORWARD, FFTW_ESTIMATE);
  });
  const core::fftw::Plan inv = core::fftw::make_plan(threads, [&] {
    return fftwf_plan_dft_3d(np[2], np[1], np[0], work_c, work_c, FFTW_BACKWARD, FFTW_ESTIMATE);
  });
  if (!fwd || !inv)
    throw runtime_failure("dipole maps: FFTW could not plan the padded grid's transforms");
  fwd.execute();
  const int pairs[6][2] = {{0, 0}, {1, 1}, {2, 2}, {0, 1}, {0, 2}, {1, 2}};
  std::array<std::vector<double>, 3> kvec;  // per axis, the frequency of each index (cycles per mm)
  for (size_t q = 0; q < 3; ++q)
    for (int i = 0; i < np[q]; ++i)
      kvec[q].push_back((i < np[q] / 2 ? i : i - np[q]) / (np[q] * grid.spacing_mm[int(q)]));
  const std::array<int, 3> off{np[0] / 2 - grid.n[0] / 2, np[1] / 2 - grid.n[1] / 2,
                               np[2] / 2 - grid.n[2] / 2};
  std::array<std::vector<float>, 6> maps;
  // Two maps per inverse transform: both are real (a real, even kernel times the transform of a
  // real χ), so IFFT[K_m·χ̂ + i·K_m'·χ̂] is map m in its real part and map m' in its imaginary part.
  // (One map per transform, taking the real part, was the same maps: the real part keeps the
  // kernel's even part only.)
  for (int m = 0; m < 6; m += 2) {
    const int a0 = pairs[m][0], b0 = pairs[m][1], a1 = pairs[m + 1][0], b1 = pairs[m + 1][1];
    detail::parallel_ranges(np[2], threads, [&](int k0, int k1) {
      for (int k = k0; k < k1; ++k)
        for (int j = 0; j < np[1]; ++j) {
          std::complex<float>* w = work.p + padded.index(0, j, k);
          const std::complex<float>* x = chi_k.p + padded.index(0, j, k);
          for (int i = 0; i < np[0]; ++i) {
            const int idx[3] = {i, j, k};
            const double kv[3] = {kvec[0][size_t(i)], kvec[1][size_t(j)], kvec[2][size_t(k)]};
            const double k2 = kv[0] * kv[0] + kv[1] * kv[1] + kv[2] * kv[2];
            // At a Nyquist index (even sizes) −k is k itself on that axis, so an off-diagonal
            // k_a·k_b is odd there: its even part, the only part a real map takes, is 0.
            auto kernel = [&](int a, int b) {
              if (!(k2 > 0)) return 0.0;
              if (a == b) return 1.0 / 3 - kv[a] * kv[a] / k2;
              if (2 * idx[a] == np[size_t(a)] || 2 * idx[b] == np[size_t(b)]) return 0.0;
              return -kv[a] * kv[b] / k2;
            };
            w[i] = x[i] * std::complex<float>(float(kernel(a0, b0) / double(total)),
                                              float(kernel(a1, b1) / double(total)));
          }
        }
    });
    inv.execute();
    auto& out0 = maps[size_t(m)];
    auto& out1 = maps[size_t(m + 1)];
    out0.resize(grid.size());
    out1.resize(grid.size());
    detail::parallel_ranges(grid.n[2], threads, [&](int k0, int k1) {
      for (int k = k0; k < k1; ++k)
        for (int j = 0; j < grid.n[1]; ++j)
          for (int i = 0; i < grid.n[0]; ++i) {
            const std::complex<float> z = work.p[padded.index(i + off[0], j + off[1], k + off[2])];
            out0[grid.index(i, j, k)] = z.real();
            out1[grid.index(i, j, k)] = z.imag();
          }
    });
  }
  return maps;
}

}  // namespace pmc::seqsim
