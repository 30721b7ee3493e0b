#pragma once
// In-place forward 3D FFT of B interleaved bases on an oversampled grid M that is non-zero only on
// the fine grid's index ranges [0, n − n/2) and [M − n/2, M) per axis (1/σ³ of it when σ = 2).
// Every pass copies a cache-sized piece into a contiguous per-thread buffer — each column (a y or z
// pass) or each basis of a row (the x pass) contiguous there, the layout FFTW's estimated plans are
// fastest on — fills the part known to be zero, transforms out of place into a second buffer and
// writes back: so nothing outside the fine ranges is ever read
// (no clearing of the whole grid between uses) and FFTW never strides through GBs (a plain strided
// z pass measured ~10× slower). Passes: z over the non-zero (x, y) columns, y over the non-zero x
// columns of every z plane wanted, x over every (y, z) row wanted. Given the rows a gather reads
// (a time node of a moving scan reads a narrow band of them), only those rows are produced: z
// writes back only their planes, y only their rows, x transforms only them. When the wanted rows
// lie on few y values (a node's lines span a narrow band of phase encodes), y goes first instead:
// y over the non-zero (x, z) columns writing back only the wanted y values, then z over those
// columns only, writing back the wanted rows — the order whose copies touch fewer points is taken
// (it depends on the rows alone, so every chunk of a node takes the same one). Deterministic: each
// piece is done by one thread.
#include <array>
#include <complex>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "pmc/core/fftw.hpp"

namespace pmc::seqsim::detail {

// A forward FFTW plan (FFTW_ESTIMATE, single-threaded: every pass already runs on the engine's
// own workers; core/fftw.hpp) of `howmany` contiguous transforms of length n one after another in
// a [howmany][n] buffer, out of place; valid (Plan::execute(in, out)) for any buffers of
// fftwf_malloc's alignment.
core::fftw::Plan plan_contiguous(int n, int howmany, std::complex<float>* in,
                                 std::complex<float>* out);

// Where the first pass's input comes from instead of the grid's fine part (the engine fills it
// from a node's voxel weights: no clearing and no scatter into the grid, which then holds only the
// passes' results). fill writes, for `count` columns one after another in buf (column c at
// buf + c·len), every element in the fine index range of `axis` (1: y, 2: z), at its oversampled
// index (as the grid holds it: (i − n/2) mod M): the columns at interleaved offsets
// [first, first + count) (x·B + basis) of the row at oversampled `other` (z for axis y, y for axis
// z). It returns false when every value it wrote is zero.
class FirstPassSource {
 public:
  virtual ~FirstPassSource() = default;
  virtual bool fill(int axis, int other, size_t first, size_t count, std::complex<float>* buf,
                    size_t len) const = 0;
};

class PrunedFft3 {
 public:
  // pitch: points per x row in memory (≥ m[0]; Nufft3::pitch).
  PrunedFft3(std::complex<float>* grid, std::array<int, 3> n, std::array<int, 3> m, int pitch,
             int n_bases, int threads);
  ~PrunedFft3();
  PrunedFft3(const PrunedFft3&) = delete;
  PrunedFft3& operator=(const PrunedFft3&) = delete;

  void clear_fine();  // zero the fine ranges (the only part execute() reads)
  // rows: My × Mz mask of the (y, z) rows wanted (nullptr: all); the others are left undefined.
  // The pass order (automatic: the cheaper for these rows; all rows: z first).
  enum class Order { automatic, z_first, y_first };
  void execute(const std::uint8_t* rows, Order order = Order::automatic,
               const FirstPassSource* source = nullptr) const;
  std::string describe() const;  // FFTW's description of the three pass plans (tests)

  struct Range {  // [first, first + count) of one axis
    int first, count;
  };

 private:
  struct Tile {
    size_t first, count;  // complex values, contiguous within a plane (z pass) or a row (y pass)
  };
  static constexpr int kTile =
      32;  // columns per y/z piece (measured best of 4..256 for the z pass)
  std::complex<float>* grid_;
  std::array<int, 3> n_, m_;
  int px_, b_, threads_;
  std::array<std::vector<Range>, 3> nonzero_;
  std::array<std::vector<int>, 3> nonzero_index_;  // all indices in the ranges, per axis
  std::array<std::vector<Range>, 3> zero_;         // the rest of each axis
  std::vector<std::complex<float>*> buffers_;      // two per thread: a pass's input, its output
  size_t x_stride_ = 0;  // per basis in the x pass's buffers (Mx rounded up to 8)
  core::fftw::Plan plan_x_, plan_y_, plan_z_;
  std::vector<Tile> z_tiles_, y_tiles_;  // the non-zero (x, y) columns / x columns, ≤ kTile wide
  void pass_z(const std::vector<std::uint8_t>& planes, const FirstPassSource* source) const;
  void pass_y(const std::vector<int>& planes, const std::uint8_t* rows) const;
  void pass_x(const std::vector<int>& rows) const;
  // y first: y over the non-zero z planes writing back the y values in ys_wanted; then z over
  // the non-zero x columns of those y values, writing back the marked rows.
  void pass_y_first(const std::vector<std::uint8_t>& ys_wanted,
                    const FirstPassSource* source) const;
  void pass_z_after_y(const std::vector<int>& ys, const std::uint8_t* rows) const;
};

}  // namespace pmc::seqsim::detail
