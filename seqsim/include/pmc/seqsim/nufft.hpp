#pragma once
// Type-2 NUFFT from a regular grid of B interleaved complex bases:
//   F_b(u) = Σ_v f_b(v) · exp(−i2π u·(v − n/2)),  u in cycles per grid sample (|u_a| < 1/2),
// by an oversampled FFT (σ·n per axis, FFTW float, pruned 1D passes over all bases at once, plans
// kept with the object) and an exponential-of-semicircle kernel of width W with deapodisation
// (FINUFFT's ES kernel, β = 2.30·W for σ = 2). Memory layout: grid[(ix + Mx(iy + My·iz))·B + b].
#include <array>
#include <cmath>
#include <complex>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "pmc/seqsim/fft_table.hpp"

namespace pmc::seqsim {
namespace detail {
class PrunedFft3;
class FirstPassSource;
}  // namespace detail

class EsKernel {
 public:
  explicit EsKernel(int width = 6, double sigma = 2.0);
  int width() const { return width_; }
  double operator()(double t) const;  // t in oversampled-grid units, support |t| ≤ W/2
  float value_f(float t) const;       // the same in float
  double fourier(double xi) const;    // ∫ φ(t) e^{−i2πξt} dt (real, even)
  // The gather's weights: w[q] ≈ φ(t − (first + q)) for q < W, first = ⌈t − W/2⌉, in float from a
  // degree-9 polynomial per tap in the offset (Chebyshev fit in double, Horner over all taps at
  // once): within 1e-7 of φ (φ's maximum is 1), as close as value_f's float exp, at a fraction
  // of the cost of W exp and sqrt. w needs room for 16 floats.
  void weights_f(double t, int first, float* w) const {
    const float y = float(2 * (double(first) - (t - half_)) - 1);  // the offset, mapped to [−1, 1]
    for (int q = 0; q < 16; ++q) w[q] = horner_[kDegree][size_t(q)];
    for (int k = kDegree - 1; k >= 0; --k)
      for (int q = 0; q < 16; ++q) w[q] = w[q] * y + horner_[size_t(k)][size_t(q)];
  }

 private:
  static constexpr int kDegree = 9;
  int width_;
  double beta_, half_;
  std::array<std::array<float, 16>, kDegree + 1> horner_{};  // [power of y][tap], taps ≥ W zero
  void fit_weights();
};

// The grid's memory is kept after a Nufft3 is destroyed and reused by the next one it is large
// enough for (its first touch is seconds of system time per GB: docs/performance.md). This hands
// the kept block back to the system.
void release_grid_memory();

class Nufft3 {
 public:
  // with_grid = false: sizes, kernel and deapodisation only — no grid, no FFT (grid access and
  // transforms are then invalid); the separable path (separable.hpp) needs no more.
  // fft_table: FFTW's speed per length to choose the oversampled lengths by (null: the rule;
  // oversampled_size); read only in the constructor.
  Nufft3(std::array<int, 3> n, int n_bases, int width = 6, double sigma = 2.0, int fft_threads = 2,
         bool with_grid = true, const FftTable* fft_table = nullptr);
  ~Nufft3();
  Nufft3(const Nufft3&) = delete;
  Nufft3& operator=(const Nufft3&) = delete;

  // Oversampled FFT sizes for a fine grid n: per axis fft_length(max(⌈σ·n⌉, 2W), fft_table) — the
  // next even 2,3,5-smooth length without a table (fft_table.hpp).
  static std::array<int, 3> oversampled_size(const std::array<int, 3>& n, double sigma, int width,
                                             const FftTable* fft_table);
  const std::array<int, 3>& n() const { return n_; }
  const std::array<int, 3>& oversampled() const { return m_; }
  // Points per x row in memory (≥ Mx: rows are padded to the offset between rows at which the
  // gather measured fastest; the FFT length stays Mx). Point (ix, iy, iz) is at ix + pitch·(iy +
  // My·iz).
  int pitch() const { return px_; }
  static int row_pitch(int mx, int bases);  // the pitch a grid of Mx points a row and B bases takes
  int n_bases() const { return n_bases_; }
  int width() const { return kernel_.width(); }
  std::size_t bytes() const;

  void clear();  // zero the fine grid's part of the oversampled grid (the rest is never read)
  // Loads basis b from fine-grid values (Grid3 order, i fastest), deapodised and zero padded.
  // Thread-safe for distinct k ranges: loads slices k in [k0, k1).
  void load_basis(int b, const std::complex<float>* values, int k0, int k1);
  void load_basis(int b, const std::complex<float>* values) { load_basis(b, values, 0, n_[2]); }
  // Direct access for fillers: the B interleaved slots of fine voxel (i,j,k), and the deapodisation
  // factor to multiply a value by before storing it there.
  std::complex<float>* slot(int i, int j, int k) {
    return grid_ + point(i, j, k) * std::size_t(n_bases_);
  }
  // Its point index ix + Mx·(iy + My·iz) in the oversampled grid (the slots are B per point).
  std::size_t point(int i, int j, int k) const;
  float deapod(int i, int j, int k) const {
    return deapod_[0][size_t(i)] * deapod_[1][size_t(j)] * deapod_[2][size_t(k)];
  }
  // Forward FFT of every basis. With a source, the first pass reads its input from it instead of
  // the fine part of the grid (pruned_fft.hpp: the engine's fill straight from a node's weights).
  void transform(const detail::FirstPassSource* source = nullptr);
  // Forward FFT exact only on the marked (y, z) rows, rows[y + My·z] != 0 (every basis, all x); the
  // other rows are left undefined. Cheaper when few rows are read (a time node of a moving scan).
  // The passes' order: z, y, x or (when the rows lie on few y values) y, z, x — the same transform,
  // rounded differently. automatic takes the one that moves fewer points for these rows.
  enum class PassOrder { automatic, z_first, y_first };
  void transform(const std::uint8_t* rows, PassOrder order = PassOrder::automatic,
                 const detail::FirstPassSource* source = nullptr);
  std::string fft_plans() const;  // FFTW's description of the pass plans (tests)
  // The first y and z kernel taps (unwrapped oversampled indices) the gather at u reads, and the
  // W × W rows from those taps, marked in a My × Mz mask: every row interpolate(u) reads.
  std::array<int, 2> first_row_taps(const double u[3]) const {
    return {first_tap(u[1], m_[1]), first_tap(u[2], m_[2])};
  }
  void mark_rows(const std::array<int, 2>& first, std::uint8_t* rows) const;
  const std::complex<float>* data() const {
    return grid_;
  }  // grid[(ix + pitch·(iy + My·iz))·B + b]
  // out[0..count) = F_b(u) for b in [b0, b0+count). Reentrant (const).
  void interpolate(const double u[3], int b0, int count, std::complex<float>* out) const;

  // Lines along x (a readout along an object axis: stationary scans): every sample of a line with
  // fixed (u_y, u_z) reads the same W × W rows with the same weights. contract_yz sums them once
  // per line, every basis, over the unwrapped x taps [x_first, x_first + nx); interpolate_x then
  // gathers a sample of that line with W taps. The same sum as interpolate in another order (float
  // rounding).
  struct XLine {
    int x_first = 0, nx = 0;
    std::vector<float> v;  // [x − x_first][2·B]: re, im of every basis
  };
  int first_x_tap(double ux) const { return first_tap(ux, m_[0]); }
  // The W kernel weights of axis a at u (cycles per fine sample) into w (room for 16 floats) and
  // the first tap's unwrapped oversampled index; tap q reads index (first + q) mod M_a.
  int taps(int a, double u, float* w) const {
    const int first = first_tap(u, m_[size_t(a)]);
    kernel_.weights_f(u * m_[size_t(a)], first, w);
    return first;
  }
  void contract_yz(double uy, double uz, int x_first, int nx, XLine& out) const;
  // F_b(ux, u_y, u_z) for b in [b0, b0+count), (u_y, u_z) those of `line`; its x taps must lie in
  // the contracted range. Reentrant (const).
  void interpolate_x(const XLine& line, double ux, int b0, int count,
                     std::complex<float>* out) const;

 private:
  int first_tap(double u, int m) const { return int(std::ceil(u * m - 0.5 * kernel_.width())); }
  std::array<int, 3> n_, m_;
  int n_bases_;
  int px_ = 0;  // pitch()
  EsKernel kernel_;
  std::array<std::vector<float>, 3> deapod_;  // 1/φ̂((v − n/2)/M) per axis
  std::complex<float>* grid_ = nullptr;
  std::size_t grid_bytes_ = 0;  // of the block holding the grid (it may be larger)
  std::unique_ptr<detail::PrunedFft3> fft_;
};

}  // namespace pmc::seqsim
