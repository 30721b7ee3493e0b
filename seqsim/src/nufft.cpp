#include "pmc/seqsim/nufft.hpp"

#include <immintrin.h>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <utility>

#include "fft_sizes.hpp"
#include "pmc/core/error.hpp"
#include "pmc/core/huge_pages.hpp"
#include "pruned_fft.hpp"

namespace pmc::seqsim {
namespace {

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

// The grid is GBs touched at random by the gather and in long strides by the FFT: on huge pages
// (pmc/core/huge_pages.hpp).
// One grid block outlives its Nufft3 and goes to the next one it is large enough for: `reproduce`
// runs ~20 scans in one process, and the first touch of a fresh 2–2.7 GB grid cost ≈ 4–5 s of
// system time per scan (docs/performance.md: the kernel zeroing its huge pages: clear_page_erms,
// 15–17 % of a fig9 scan's profile). The block's stale contents are never read: the FFT's first
// pass reads the fine part (cleared and loaded by load_basis, or not read at all with a
// FirstPassSource), later passes only what earlier ones wrote, and the gather only the rows
// produced (its over-read of ≤ 2 floats is dropped). Concurrent engines (the ablation's threads)
// each get their own block; the larger is kept when both come back.
class GridStore {
 public:
  static GridStore& instance() {
    static GridStore store;
    return store;
  }
  std::complex<float>* take(size_t bytes, size_t& got) {
    const size_t rounded = core::huge_rounded(bytes + 64);  // + the gather's over-read
    void* stale = nullptr;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (block_ && bytes_ >= rounded) {
        got = bytes_;
        return static_cast<std::complex<float>*>(std::exchange(block_, nullptr));
      }
      stale = std::exchange(block_, nullptr);  // too small: release it before asking for more
    }
    core::free_huge(stale);
    got = rounded;
    return static_cast<std::complex<float>*>(core::try_allocate_huge(rounded));
  }
  void give(std::complex<float>* p, size_t bytes) {
    void* drop = p;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (!block_ || bytes > bytes_) {
        drop = std::exchange(block_, p);
        bytes_ = bytes;
      }
    }
    core::free_huge(drop);
  }
  void release() {
    std::lock_guard<std::mutex> lock(mutex_);
    core::free_huge(std::exchange(block_, nullptr));
  }

 private:
  std::mutex mutex_;
  void* block_ = nullptr;
  size_t bytes_ = 0;
};

}  // namespace

EsKernel::EsKernel(int width, double sigma)
    : width_(width), beta_(2.30 * width), half_(0.5 * width) {
  if (width < 2 || width > 16)
    throw bad_input("nufft: kernel width=" + std::to_string(width) + " must be in 2..16");
  if (!(sigma >= 1.25))
    throw bad_input("nufft: oversampling sigma=" + std::to_string(sigma) + " must be >= 1.25");
  if (sigma < 1.9)
    beta_ = M_PI * std::sqrt(width * width / (sigma * sigma) * (sigma - 0.5) * (sigma - 0.5) - 0.8);
  fit_weights();
}

// Tap q as a function of the offset d = first − (t − W/2) ∈ [0, 1): φ(W/2 − q − d). Interpolated at
// the Chebyshev points of y = 2d − 1 in double, converted to powers of y (the coefficients stay
// below 1.2 in sum: a smooth bump, so Horner in float loses nothing).
void EsKernel::fit_weights() {
  constexpr int N = kDegree + 1;
  for (int q = 0; q < width_; ++q) {
    double f[N], cheb[N] = {};
    for (int j = 0; j < N; ++j) {
      const double y = std::cos(M_PI * (j + 0.5) / N);
      f[j] = (*this)(half_ - q - 0.5 * (y + 1));
    }
    for (int k = 0; k < N; ++k) {
      for (int j = 0; j < N; ++j) cheb[k] += f[j] * std::cos(M_PI * k * (j + 0.5) / N);
      cheb[k] *= (k == 0 ? 1.0 : 2.0) / N;
    }
    // Σ cheb_k T_k(y) in powers of y: T_{k+1} = 2y·T_k − T_{k−1}.
    double t_prev[N] = {1}, t_cur[N] = {0, 1}, power[N] = {};
    power[0] = cheb[0];
    for (int i = 0; i < N; ++i) power[i] += cheb[1] * t_cur[i];
    for (int k = 2; k < N; ++k) {
      double t_next[N] = {};
      for (int i = 0; i < N; ++i) t_next[i] = (i > 0 ? 2 * t_cur[i - 1] : 0) - t_prev[i];
      for (int i = 0; i < N; ++i) {
        power[i] += cheb[k] * t_next[i];
        t_prev[i] = t_cur[i];
        t_cur[i] = t_next[i];
      }
    }
    for (int i = 0; i < N; ++i) horner_[size_t(i)][size_t(q)] = float(power[i]);
  }
}

double EsKernel::operator()(double t) const {
  const double z = t / half_;
  if (std::abs(z) >= 1) return 0;
  return std::exp(beta_ * (std::sqrt(1 - z * z) - 1));
}

float EsKernel::value_f(float t) const {
  const float z = t / float(half_);
  if (std::abs(z) >= 1.0f) return 0.0f;
  return std::exp(float(beta_) * (std::sqrt(1.0f - z * z) - 1.0f));
}

double EsKernel::fourier(double xi) const {
  static thread_local std::vector<double> x, w;
  if (x.empty()) gauss_legendre(200, x, w);
  double s = 0;
  for (size_t i = 0; i < x.size(); ++i) {
    const double t = x[i] * half_;
    s += w[i] * (*this)(t)*std::cos(2 * M_PI * xi * t);
  }
  return 2 * half_ * s;
}

std::array<int, 3> Nufft3::oversampled_size(const std::array<int, 3>& n, double sigma, int width,
                                            const FftTable* fft_table) {
  std::array<int, 3> m{};
  for (size_t a = 0; a < 3; ++a)
    m[a] = fft_length(std::max(int(std::ceil(sigma * n[a])), 2 * width), fft_table);
  return m;
}

Nufft3::Nufft3(std::array<int, 3> n, int n_bases, int width, double sigma, int fft_threads,
               bool with_grid, const FftTable* fft_table)
    : n_(n), n_bases_(n_bases), kernel_(width, sigma) {
  for (int a = 0; a < 3; ++a) {
    if (n[size_t(a)] < 1)
      throw internal_error("nufft: grid size " + std::to_string(n[size_t(a)]) + " must be >= 1");
    m_[size_t(a)] = oversampled_size(n, sigma, width, fft_table)[size_t(a)];
    auto& d = deapod_[size_t(a)];
    d.resize(size_t(n[size_t(a)]));
    const int centre = n[size_t(a)] / 2;
    for (int v = 0; v < n[size_t(a)]; ++v)
      d[size_t(v)] = float(1.0 / kernel_.fourier(double(v - centre) / m_[size_t(a)]));
  }
  if (n_bases < 1)
    throw internal_error("nufft: n_bases=" + std::to_string(n_bases) + " must be >= 1");
  px_ = detail::row_pitch(m_[0], n_bases);
  if (!with_grid) return;
  const size_t count = size_t(px_) * m_[1] * m_[2] * size_t(n_bases);
  grid_ = GridStore::instance().take(count * sizeof(std::complex<float>), grid_bytes_);
  if (!grid_)
    throw runtime_failure("nufft: cannot allocate " + std::to_string(count * 8 >> 20) + " MiB");
  fft_ = std::make_unique<detail::PrunedFft3>(grid_, n_, m_, px_, n_bases_, fft_threads);
}

Nufft3::~Nufft3() {
  fft_.reset();
  if (grid_) GridStore::instance().give(grid_, grid_bytes_);
}

void release_grid_memory() { GridStore::instance().release(); }

int Nufft3::row_pitch(int mx, int bases) { return detail::row_pitch(mx, bases); }

std::size_t Nufft3::bytes() const {
  return grid_ ? size_t(px_) * m_[1] * m_[2] * size_t(n_bases_) * 8 : 0;
}

void Nufft3::clear() { fft_->clear_fine(); }

void Nufft3::load_basis(int b, const std::complex<float>* values, int k0, int k1) {
  const size_t B = size_t(n_bases_);
  for (int k = k0; k < k1; ++k) {
    const int kc = k - n_[2] / 2, mk = (kc + m_[2]) % m_[2];
    for (int j = 0; j < n_[1]; ++j) {
      const int jc = j - n_[1] / 2, mj = (jc + m_[1]) % m_[1];
      const float dkj = deapod_[2][size_t(k)] * deapod_[1][size_t(j)];
      const std::complex<float>* src =
          values + size_t(n_[0]) * (size_t(j) + size_t(n_[1]) * size_t(k));
      std::complex<float>* row =
          grid_ + size_t(px_) * (size_t(mj) + size_t(m_[1]) * size_t(mk)) * B + size_t(b);
      for (int i = 0; i < n_[0]; ++i) {
        const int mi = (i - n_[0] / 2 + m_[0]) % m_[0];
        row[size_t(mi) * B] = src[i] * (dkj * deapod_[0][size_t(i)]);
      }
    }
  }
}

std::size_t Nufft3::point(int i, int j, int k) const {
  const int mi = (i - n_[0] / 2 + m_[0]) % m_[0], mj = (j - n_[1] / 2 + m_[1]) % m_[1],
            mk = (k - n_[2] / 2 + m_[2]) % m_[2];
  return size_t(mi) + size_t(px_) * (size_t(mj) + size_t(m_[1]) * size_t(mk));
}

void Nufft3::transform(const detail::FirstPassSource* source) {
  fft_->execute(nullptr, detail::PrunedFft3::Order::automatic, source);
}

std::string Nufft3::fft_plans() const { return fft_->describe(); }

void Nufft3::transform(const std::uint8_t* rows, PassOrder order,
                       const detail::FirstPassSource* source) {
  using O = detail::PrunedFft3::Order;
  fft_->execute(rows,
                order == PassOrder::y_first   ? O::y_first
                : order == PassOrder::z_first ? O::z_first
                                              : O::automatic,
                source);
}

void Nufft3::mark_rows(const std::array<int, 2>& first, std::uint8_t* rows) const {
  const int W = kernel_.width();
  for (int qz = 0; qz < W; ++qz) {
    const int z = ((first[1] + qz) % m_[2] + m_[2]) % m_[2];
    for (int qy = 0; qy < W; ++qy)
      rows[size_t(((first[0] + qy) % m_[1] + m_[1]) % m_[1]) + size_t(m_[1]) * size_t(z)] = 1;
  }
}

namespace {

// The gather's tap loops, compiled for every width (a chunk's count of bases): against one
// runtime-sized loop they are 3.4× faster on a fig8 scan's gather (54.5 → 15.8 CPU-s,
// docs/performance.md; bench_seqsim BM_GatherInOrder for the widths of 1–3 coils).
// Four floats at a time with an explicit multiply, then add: every width (a chunk's count of bases)
// does the same operations on each float, so a layout that gathers a sample's bases in two calls
// (gather_lines' carry) gives the same bits as one call — auto-vectorised loops did not (GCC chose
// the contraction per width). Never fused, whatever the instruction-set level (and the build never
// contracts, cmake/PmcArch.cmake): an x86-64-v2 build and a -march=native one round alike. A width
// that is not a multiple of 4 floats reads up to 2 floats past the bases asked for (the next slots,
// or the grid's padding) and drops them.
inline __m128 mul_add(__m128 a, __m128 b, __m128 c) { return _mm_add_ps(_mm_mul_ps(a, b), c); }

// Σ over the W² (y, z) rows of wyz·Σ_x wx·grid, n4 vectors of 4 floats per grid point (N4 > 0:
// known at compile time; 0: any n4 ≤ 32).
template <int N4>
void accumulate(const float* g, const size_t* rows, const size_t* xo, const float* wx,
                const float* wyz, int W, int n4, __m128* acc) {
  constexpr int kMax = N4 > 0 ? N4 : 32;
  const int n = N4 > 0 ? N4 : n4;
  for (int r = 0; r < W * W; ++r) {
    const float* base = g + rows[r];
    __m128 ra[kMax];
    for (int f = 0; f < n; ++f) ra[f] = _mm_setzero_ps();
    for (int qx = 0; qx < W; ++qx) {
      const __m128 w = _mm_set1_ps(wx[qx]);
      const float* p = base + xo[qx];
      for (int f = 0; f < n; ++f) ra[f] = mul_add(w, _mm_loadu_ps(p + 4L * f), ra[f]);
    }
    const __m128 w = _mm_set1_ps(wyz[r]);
    for (int f = 0; f < n; ++f) acc[f] = mul_add(w, ra[f], acc[f]);
  }
}

}  // namespace

void Nufft3::interpolate(const double u[3], int b0, int count, std::complex<float>* out) const {
  const int W = kernel_.width();
  float w[3][16];
  int idx[3][16] = {};
  for (int a = 0; a < 3; ++a) {
    const double t = u[a] * m_[size_t(a)];
    const int first = first_tap(u[a], m_[size_t(a)]);
    kernel_.weights_f(t, first, w[a]);
    for (int q = 0; q < W; ++q) {
      int m = (first + q) % m_[size_t(a)];
      idx[a][q] = m < 0 ? m + m_[size_t(a)] : m;
    }
  }
  const size_t B2 = 2 * size_t(n_bases_);
  size_t rows[256], xo[16];
  float wyz[256];
  for (int qz = 0; qz < W; ++qz)
    for (int qy = 0; qy < W; ++qy) {
      rows[qz * W + qy] =
          (size_t(px_) * (size_t(idx[1][qy]) + size_t(m_[1]) * size_t(idx[2][qz]))) * B2 +
          2 * size_t(b0);
      wyz[qz * W + qy] = w[2][qz] * w[1][qy];
    }
  for (int qx = 0; qx < W; ++qx) xo[qx] = size_t(idx[0][qx]) * B2;
  const int n4 = (2 * count + 3) / 4;
  __m128 acc[32];
  for (int f = 0; f < n4; ++f) acc[f] = _mm_setzero_ps();
  const float* g = reinterpret_cast<const float*>(grid_);
  switch (n4) {
    case 1:
      accumulate<1>(g, rows, xo, w[0], wyz, W, n4, acc);
      break;
    case 2:
      accumulate<2>(g, rows, xo, w[0], wyz, W, n4, acc);
      break;
    case 3:
      accumulate<3>(g, rows, xo, w[0], wyz, W, n4, acc);
      break;
    case 4:
      accumulate<4>(g, rows, xo, w[0], wyz, W, n4, acc);
      break;
    case 6:
      accumulate<6>(g, rows, xo, w[0], wyz, W, n4, acc);
      break;
    case 8:
      accumulate<8>(g, rows, xo, w[0], wyz, W, n4, acc);
      break;
    default:
      accumulate<0>(g, rows, xo, w[0], wyz, W, n4, acc);
  }
  alignas(16) float sum[128];
  for (int f = 0; f < n4; ++f) _mm_store_ps(sum + 4L * f, acc[f]);
  for (int b = 0; b < count; ++b) out[b] = {sum[2L * b], sum[2L * b + 1]};
}

void Nufft3::contract_yz(double uy, double uz, int x_first, int nx, XLine& out) const {
  const int W = kernel_.width();
  const size_t B2 = 2 * size_t(n_bases_);
  float w[2][16];
  size_t row[2][16];  // the y and z taps' offsets of their rows, in floats
  const double u[2] = {uy, uz};
  for (int a = 0; a < 2; ++a) {
    const int m = m_[size_t(a + 1)], first = first_tap(u[a], m);
    kernel_.weights_f(u[a] * m, first, w[a]);
    for (int q = 0; q < W; ++q) {
      const int i = ((first + q) % m + m) % m;
      row[a][q] =
          a == 0 ? size_t(px_) * size_t(i) * B2 : size_t(px_) * size_t(m_[1]) * size_t(i) * B2;
    }
  }
  out.x_first = x_first;
  out.nx = nx;
  out.v.assign(size_t(nx) * B2 + 4,
               0.0f);  // + the floats interpolate_x may read past the last basis
  const float* g = reinterpret_cast<const float*>(grid_);
  // The x range is contiguous in memory between wraps: a flat axpy per row and run.
  for (int qz = 0; qz < W; ++qz)
    for (int qy = 0; qy < W; ++qy) {
      const float wyz = w[1][qz] * w[0][qy];
      const float* r = g + row[1][qz] + row[0][qy];
      float* v = out.v.data();
      for (int done = 0, x = ((x_first % m_[0]) + m_[0]) % m_[0]; done < nx; x = 0) {
        const int run = std::min(nx - done, m_[0] - x);
        const float* p = r + size_t(x) * B2;
        for (size_t f = 0, e = size_t(run) * B2; f < e; ++f) v[f] += wyz * p[f];
        v += size_t(run) * B2;
        done += run;
      }
    }
}

void Nufft3::interpolate_x(const XLine& line, double ux, int b0, int count,
                           std::complex<float>* out) const {
  const int W = kernel_.width();
  const size_t B2 = 2 * size_t(n_bases_);
  const int first = first_tap(ux, m_[0]);
  float wq[16];
  kernel_.weights_f(ux * m_[0], first, wq);
  const int n4 = (2 * count + 3) / 4;  // as accumulate: whole vectors, the extra floats dropped
  __m128 acc[32];
  for (int f = 0; f < n4; ++f) acc[f] = _mm_setzero_ps();
  const float* v = line.v.data() + size_t(first - line.x_first) * B2 + 2 * size_t(b0);
  for (int q = 0; q < W; ++q) {
    const __m128 wx = _mm_set1_ps(wq[q]);
    const float* p = v + size_t(q) * B2;
    for (int f = 0; f < n4; ++f) acc[f] = mul_add(wx, _mm_loadu_ps(p + 4L * f), acc[f]);
  }
  alignas(16) float sum[128];
  for (int f = 0; f < n4; ++f) _mm_store_ps(sum + 4L * f, acc[f]);
  for (int b = 0; b < count; ++b) out[b] = {sum[2L * b], sum[2L * b + 1]};
}

}  // namespace pmc::seqsim
