#include "pmc/seqsim/nufft.hpp"

#include <fftw3.h>
#include <sys/mman.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <mutex>

#include "parallel.hpp"
#include "pmc/error.hpp"

namespace pmc::seqsim {
namespace {

std::mutex& planner_mutex() {
  static std::mutex m;
  return m;
}

// Gauss–Legendre nodes/weights on [0, 1] (Newton on P_n), for the kernel's Fourier transform.
void gauss_legendre(int n, std::vector<double>& x, std::vector<double>& w) {
  x.resize(size_t(n));
  w.resize(size_t(n));
  for (int i = 0; i < n; ++i) {
    double z = std::cos(M_PI * (i + 0.75) / (n + 0.5)), dp = 0;
    for (int it = 0; it < 100; ++it) {
      double p0 = 1, p1 = z;
      for (int k = 2; k <= n; ++k) {
        const double p2 = ((2 * k - 1) * z * p1 - (k - 1) * p0) / k;
        p0 = p1;
        p1 = p2;
      }
      dp = n * (z * p1 - p0) / (z * z - 1);
      const double dz = p1 / dp;
      z -= dz;
      if (std::abs(dz) < 1e-15) break;
    }
    x[size_t(i)] = 0.5 * (1 - z);
    w[size_t(i)] = 1.0 / ((1 - z * z) * dp * dp);
  }
}

// The grid is GBs touched at random by the gather and in long strides by the FFT: on 2 MiB pages
// (transparent huge pages, "madvise" mode on Debian) the page faults of its first touch and the
// TLB misses cost far less than on 4 KiB pages. Memory from here is released with std::free.
std::complex<float>* allocate_huge(size_t bytes) {
  constexpr size_t kHuge = size_t(2) << 20;
  const size_t rounded = (bytes + kHuge - 1) / kHuge * kHuge;
  void* p = std::aligned_alloc(kHuge, rounded);
  if (p) madvise(p, rounded, MADV_HUGEPAGE);  // advice only: its failure changes nothing
  return static_cast<std::complex<float>*>(p);
}

int fft_size(int n) {  // next size with factors 2, 3, 5 only
  for (int m = n;; ++m) {
    int r = m;
    for (int f : {2, 3, 5})
      while (r % f == 0) r /= f;
    if (r == 1) return m;
  }
}

}  // namespace

EsKernel::EsKernel(int width, double sigma) : width_(width), beta_(2.30 * width), half_(0.5 * width) {
  if (width < 2 || width > 16) throw bad_input("nufft: kernel width=" + std::to_string(width) + " must be in 2..16");
  if (!(sigma >= 1.25)) throw bad_input("nufft: oversampling sigma=" + std::to_string(sigma) + " must be >= 1.25");
  if (sigma < 1.9) beta_ = M_PI * std::sqrt(width * width / (sigma * sigma) * (sigma - 0.5) * (sigma - 0.5) - 0.8);
}

double EsKernel::operator()(double t) const {
  const double z = t / half_;
  if (std::abs(z) >= 1) return 0;
  return std::exp(beta_ * (std::sqrt(1 - z * z) - 1));
}

double EsKernel::fourier(double xi) const {
  static thread_local std::vector<double> x, w;
  if (x.empty()) gauss_legendre(200, x, w);
  double s = 0;
  for (size_t i = 0; i < x.size(); ++i) {
    const double t = x[i] * half_;
    s += w[i] * (*this)(t) * std::cos(2 * M_PI * xi * t);
  }
  return 2 * half_ * s;
}

std::array<int, 3> Nufft3::oversampled_size(const std::array<int, 3>& n, double sigma, int width) {
  std::array<int, 3> m{};
  for (size_t a = 0; a < 3; ++a) m[a] = fft_size(std::max(int(std::ceil(sigma * n[a])), 2 * width));
  return m;
}

Nufft3::Nufft3(std::array<int, 3> n, int n_bases, int width, double sigma, int fft_threads)
    : n_(n), n_bases_(n_bases), kernel_(width, sigma) {
  for (int a = 0; a < 3; ++a) {
    if (n[size_t(a)] < 1) throw bad_input("nufft: grid size " + std::to_string(n[size_t(a)]) + " must be >= 1");
    m_[size_t(a)] = oversampled_size(n, sigma, width)[size_t(a)];
    auto& d = deapod_[size_t(a)];
    d.resize(size_t(n[size_t(a)]));
    for (int v = 0; v < n[size_t(a)]; ++v)
      d[size_t(v)] = float(1.0 / kernel_.fourier(double(v - n[size_t(a)] / 2) / m_[size_t(a)]));
  }
  if (n_bases < 1) throw bad_input("nufft: n_bases=" + std::to_string(n_bases) + " must be >= 1");
  const size_t count = size_t(m_[0]) * m_[1] * m_[2] * size_t(n_bases);
  grid_ = allocate_huge(count * sizeof(std::complex<float>));
  if (!grid_) throw runtime_failure("nufft: cannot allocate " + std::to_string(count * 8 >> 20) + " MiB");
  plan_pruned(fft_threads);
}

// The zero-padded grid is non-zero only on the fine grid's index ranges [0, n − n/2) and
// [M − n/2, M) per axis (1/σ³ of it), so the 3D FFT is done as 1D passes that skip what is still
// zero: x only over rows in the non-zero (y, z) ranges, y only over the non-zero z planes, then z
// over everything. All passes keep the B bases interleaved as FFTW's innermost vector loop.
void Nufft3::plan_pruned(int fft_threads) {
  std::lock_guard<std::mutex> lock(planner_mutex());
  static const bool threads_ok = fftwf_init_threads() != 0;
  if (threads_ok) fftwf_plan_with_nthreads(std::max(1, fft_threads));
  using Range = std::array<int, 2>;  // first, count
  auto ranges = [&](int a) {
    std::vector<Range> r{{0, n_[size_t(a)] - n_[size_t(a)] / 2}};
    if (n_[size_t(a)] / 2 > 0) r.push_back({m_[size_t(a)] - n_[size_t(a)] / 2, n_[size_t(a)] / 2});
    return r;
  };
  const int B = n_bases_, sx = B, sy = m_[0] * B, sz = m_[0] * m_[1] * B;
  auto* g = reinterpret_cast<fftwf_complex*>(grid_);
  auto add = [&](int n, int stride, std::vector<fftwf_iodim> loops, size_t offset) {
    const fftwf_iodim dim{n, stride, stride};
    fftwf_complex* p = g + offset;
    fftwf_plan plan = fftwf_plan_guru_dft(1, &dim, int(loops.size()), loops.data(), p, p, FFTW_FORWARD, FFTW_ESTIMATE);
    if (!plan) throw runtime_failure("nufft: FFTW could not plan the oversampled grid");
    plans_.push_back(plan);
  };
  for (const Range& y : ranges(1))
    for (const Range& z : ranges(2))
      add(m_[0], sx, {{B, 1, 1}, {y[1], sy, sy}, {z[1], sz, sz}}, size_t(y[0]) * size_t(sy) + size_t(z[0]) * size_t(sz));
  for (const Range& z : ranges(2)) add(m_[1], sy, {{sy, 1, 1}, {z[1], sz, sz}}, size_t(z[0]) * size_t(sz));
  // z: FFTW straight on the grid strides Mx·My·B·8 bytes between points (a page or more), which
  // measured ~10× slower than copying kZTile adjacent columns of all Mz planes into a contiguous
  // buffer, transforming them there and copying back; tiles are split over our own threads.
  fftwf_plan_with_nthreads(1);
  z_columns_ = sz;
  for (int t = 0; t < std::max(1, fft_threads); ++t)
    z_buffers_.push_back(fftwf_malloc(size_t(m_[2]) * kZTile * sizeof(fftwf_complex)));
  for (void* b : z_buffers_)
    if (!b) throw runtime_failure("nufft: cannot allocate the z-pass buffers");
  const fftwf_iodim dim{m_[2], kZTile, kZTile}, tile{kZTile, 1, 1};
  auto* buf = static_cast<fftwf_complex*>(z_buffers_[0]);
  z_plan_ = fftwf_plan_guru_dft(1, &dim, 1, &tile, buf, buf, FFTW_FORWARD, FFTW_ESTIMATE);
  if (!z_plan_) throw runtime_failure("nufft: FFTW could not plan the oversampled grid's z pass");
}

Nufft3::~Nufft3() {
  {
    std::lock_guard<std::mutex> lock(planner_mutex());
    for (void* p : plans_) fftwf_destroy_plan(static_cast<fftwf_plan>(p));
    if (z_plan_) fftwf_destroy_plan(static_cast<fftwf_plan>(z_plan_));
  }
  for (void* b : z_buffers_) fftwf_free(b);
  std::free(grid_);
}

std::size_t Nufft3::bytes() const { return size_t(m_[0]) * m_[1] * m_[2] * size_t(n_bases_) * 8; }

void Nufft3::clear() { std::memset(static_cast<void*>(grid_), 0, bytes()); }

void Nufft3::load_basis(int b, const std::complex<float>* values, int k0, int k1) {
  const size_t B = size_t(n_bases_);
  for (int k = k0; k < k1; ++k) {
    const int kc = k - n_[2] / 2, mk = (kc + m_[2]) % m_[2];
    for (int j = 0; j < n_[1]; ++j) {
      const int jc = j - n_[1] / 2, mj = (jc + m_[1]) % m_[1];
      const float dkj = deapod_[2][size_t(k)] * deapod_[1][size_t(j)];
      const std::complex<float>* src = values + size_t(n_[0]) * (size_t(j) + size_t(n_[1]) * size_t(k));
      std::complex<float>* row = grid_ + size_t(m_[0]) * (size_t(mj) + size_t(m_[1]) * size_t(mk)) * B + size_t(b);
      for (int i = 0; i < n_[0]; ++i) {
        const int mi = (i - n_[0] / 2 + m_[0]) % m_[0];
        row[size_t(mi) * B] = src[i] * (dkj * deapod_[0][size_t(i)]);
      }
    }
  }
}

std::complex<float>* Nufft3::slot(int i, int j, int k) {
  const int mi = (i - n_[0] / 2 + m_[0]) % m_[0], mj = (j - n_[1] / 2 + m_[1]) % m_[1],
            mk = (k - n_[2] / 2 + m_[2]) % m_[2];
  return grid_ + (size_t(mi) + size_t(m_[0]) * (size_t(mj) + size_t(m_[1]) * size_t(mk))) * size_t(n_bases_);
}

void Nufft3::transform() {
  for (void* p : plans_) fftwf_execute(static_cast<fftwf_plan>(p));
  const size_t columns = size_t(z_columns_), tiles = (columns + kZTile - 1) / kZTile, mz = size_t(m_[2]);
  const int threads = int(z_buffers_.size());
  detail::parallel_slices(int(tiles), threads, [&](int t, int b, int e) {
    auto* buf = static_cast<std::complex<float>*>(z_buffers_[size_t(t)]);
    for (int tile = b; tile < e; ++tile) {
      const size_t c0 = size_t(tile) * kZTile, w = std::min<size_t>(kZTile, columns - c0);
      for (size_t z = 0; z < mz; ++z) std::memcpy(buf + z * kZTile, grid_ + z * columns + c0, w * sizeof(*buf));
      fftwf_execute_dft(static_cast<fftwf_plan>(z_plan_), reinterpret_cast<fftwf_complex*>(buf),
                        reinterpret_cast<fftwf_complex*>(buf));
      for (size_t z = 0; z < mz; ++z) std::memcpy(grid_ + z * columns + c0, buf + z * kZTile, w * sizeof(*buf));
    }
  });
}

void Nufft3::interpolate(const double u[3], int b0, int count, std::complex<float>* out) const {
  const int W = kernel_.width();
  float w[3][16];
  int idx[3][16];
  for (int a = 0; a < 3; ++a) {
    const double t = u[a] * m_[size_t(a)];
    const int first = int(std::ceil(t - 0.5 * W));
    for (int q = 0; q < W; ++q) {
      w[a][q] = float(kernel_(t - (first + q)));
      int m = (first + q) % m_[size_t(a)];
      idx[a][q] = m < 0 ? m + m_[size_t(a)] : m;
    }
  }
  const size_t B = size_t(n_bases_);
  const int n2 = 2 * count;
  float acc[128] = {};
  float row_acc[128];
  const float* g = reinterpret_cast<const float*>(grid_);
  for (int qz = 0; qz < W; ++qz)
    for (int qy = 0; qy < W; ++qy) {
      const float wyz = w[2][qz] * w[1][qy];
      const size_t row = size_t(m_[0]) * (size_t(idx[1][qy]) + size_t(m_[1]) * size_t(idx[2][qz]));
      std::fill(row_acc, row_acc + n2, 0.0f);
      for (int qx = 0; qx < W; ++qx) {
        const float* p = g + 2 * ((row + size_t(idx[0][qx])) * B + size_t(b0));
        const float wx = w[0][qx];
        for (int f = 0; f < n2; ++f) row_acc[f] += wx * p[f];
      }
      for (int f = 0; f < n2; ++f) acc[f] += wyz * row_acc[f];
    }
  for (int b = 0; b < count; ++b) out[b] = {acc[2 * b], acc[2 * b + 1]};
}

}  // namespace pmc::seqsim
