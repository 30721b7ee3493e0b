#pragma once
// In-place forward 3D FFT of B interleaved bases on an oversampled grid M that is non-zero only on
// the fine grid's index ranges [0, n − n/2) and [M − n/2, M) per axis (1/σ³ of it when σ = 2).
// Every pass copies a cache-sized piece into a contiguous per-thread buffer, fills the part known
// to be zero there, transforms and writes back: so nothing outside the fine ranges is ever read
// (no clearing of the whole grid between uses) and FFTW never strides through GBs (a plain strided
// z pass measured ~10× slower). Passes: x over the non-zero (y, z) rows, y over the non-zero z
// planes, z over everything. Deterministic: each piece is done by one thread.
#include <array>
#include <complex>
#include <vector>

namespace pmc::seqsim::detail {

class PrunedFft3 {
 public:
  PrunedFft3(std::complex<float>* grid, std::array<int, 3> n, std::array<int, 3> m, int n_bases, int threads);
  ~PrunedFft3();
  PrunedFft3(const PrunedFft3&) = delete;
  PrunedFft3& operator=(const PrunedFft3&) = delete;

  void clear_fine();  // zero the fine ranges (the only part execute() reads)
  void execute() const;

 private:
  struct Range {
    int first, count;
  };
  static constexpr int kTile = 32;  // columns per y/z piece (measured best of 4..256 for the z pass)
  std::complex<float>* grid_;
  std::array<int, 3> n_, m_;
  int b_, threads_;
  std::array<std::vector<Range>, 3> nonzero_;
  std::array<std::vector<int>, 3> nonzero_index_;  // all indices in the ranges, per axis
  std::vector<std::complex<float>*> buffers_;       // one per thread
  void *plan_x_ = nullptr, *plan_y_ = nullptr, *plan_z_ = nullptr;
  void pass_x() const;
  void pass_y() const;
  void pass_z() const;
};

}  // namespace pmc::seqsim::detail
