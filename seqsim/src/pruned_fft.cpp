#include "pruned_fft.hpp"

#include <fftw3.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>

#include "parallel.hpp"
#include "pmc/core/error.hpp"

namespace pmc::seqsim::detail {
namespace {

using cfloat = std::complex<float>;

fftwf_complex* fc(cfloat* p) { return reinterpret_cast<fftwf_complex*>(p); }

}  // namespace

// Plans `howmany` contiguous transforms of length n, one after another (a [howmany][n] buffer): the
// layout of the y and z passes. FFTW's estimated plans for it run 1.5–3× faster than for the
// interleaved [n][howmany] layout (e.g. n = 400: 1.6 against 4.8–7.1 ns a point), and each
// column's arithmetic is the same whatever its place in the batch. Single-threaded: a threaded
// plan would split every small batch over FFTW's threads as well (in `reproduce`, after a
// recon's 2-thread plans, that cost ≈ 1.8× the FFT CPU and ≈ 25 M context switches).
core::fftw::Plan plan_contiguous(int n, int howmany, cfloat* in, cfloat* out) {
  const fftwf_iodim dim{n, 1, 1}, vec{howmany, n, n};
  core::fftw::Plan p = core::fftw::make_plan(1, [&] {
    return fftwf_plan_guru_dft(1, &dim, 1, &vec, fc(in), fc(out), FFTW_FORWARD, FFTW_ESTIMATE);
  });
  if (!p) throw runtime_failure("nufft: FFTW could not plan a pass of the oversampled grid");
  return p;
}

PrunedFft3::PrunedFft3(cfloat* grid, std::array<int, 3> n, std::array<int, 3> m, int pitch,
                       int n_bases, int threads)
    : grid_(grid), n_(n), m_(m), px_(pitch), b_(n_bases), threads_(std::max(1, threads)) {
  for (size_t a = 0; a < 3; ++a) {
    nonzero_[a].push_back({0, n[a] - n[a] / 2});
    if (n[a] / 2 > 0) nonzero_[a].push_back({m[a] - n[a] / 2, n[a] / 2});
    for (const Range& r : nonzero_[a])
      for (int i = r.first; i < r.first + r.count; ++i) nonzero_index_[a].push_back(i);
    const int zero_end = n[a] / 2 > 0 ? m[a] - n[a] / 2 : m[a];
    if (n[a] - n[a] / 2 < zero_end)
      zero_[a].push_back({n[a] - n[a] / 2, zero_end - (n[a] - n[a] / 2)});
  }
  const size_t B = size_t(b_);
  for (const Range& r : nonzero_[0])
    for (size_t c = size_t(r.first) * B, end = size_t(r.first + r.count) * B; c < end; c += kTile)
      y_tiles_.push_back({c, std::min<size_t>(kTile, end - c)});
  for (int y : nonzero_index_[1])
    for (const Tile& t : y_tiles_)
      z_tiles_.push_back({size_t(y) * size_t(px_) * B + t.first, t.count});
  x_stride_ = (size_t(m[0]) + 7) / 8 * 8;  // 64 bytes: every basis's row aligned like the first
  const size_t words =
      std::max({x_stride_ * size_t(b_), size_t(m[1]) * kTile, size_t(m[2]) * kTile});
  for (int t = 0; t < 2 * threads_; ++t) {  // per thread: input, output
    buffers_.push_back(static_cast<cfloat*>(fftwf_malloc(words * sizeof(cfloat))));
    if (!buffers_.back()) throw runtime_failure("nufft: cannot allocate the FFT pass buffers");
  }
  // fftwf_malloc: every buffer has the same alignment, so the plans serve every thread's pair.
  // x: one transform, run per basis (pass_x), so that the result does not depend on the chunk's B.
  plan_x_ = plan_contiguous(m[0], 1, buffers_[0], buffers_[1]);
  plan_y_ = plan_contiguous(m[1], kTile, buffers_[0], buffers_[1]);
  plan_z_ = plan_contiguous(m[2], kTile, buffers_[0], buffers_[1]);
}

PrunedFft3::~PrunedFft3() {
  for (core::fftw::Plan* p : {&plan_x_, &plan_y_, &plan_z_}) p->reset();
  for (cfloat* b : buffers_) fftwf_free(b);
}

std::string PrunedFft3::describe() const {
  std::string out;
  for (const core::fftw::Plan* p : {&plan_x_, &plan_y_, &plan_z_})
    if (*p) out += p->describe() + "\n";
  return out;
}

void PrunedFft3::clear_fine() {
  const size_t B = size_t(b_), sy = size_t(px_) * B, sz = sy * size_t(m_[1]);
  for (int k : nonzero_index_[2])
    for (int j : nonzero_index_[1])
      for (const Range& r : nonzero_[0])
        std::memset(
            static_cast<void*>(grid_ + size_t(k) * sz + size_t(j) * sy + size_t(r.first) * B), 0,
            size_t(r.count) * B * sizeof(cfloat));
}

void PrunedFft3::execute(const std::uint8_t* rows, Order order,
                         const FirstPassSource* source) const {
  const size_t my = size_t(m_[1]), mz = size_t(m_[2]);
  std::vector<std::uint8_t> wanted(mz, rows ? 0 : 1), wanted_y(my, rows ? 0 : 1);
  std::vector<int> planes, ys, row_list;
  for (size_t z = 0; z < mz; ++z)
    for (size_t y = 0; y < my; ++y)
      if (!rows || rows[y + my * z]) {
        wanted[z] = wanted_y[y] = 1;
        row_list.push_back(int(y + my * z));
      }
  for (size_t z = 0; z < mz; ++z)
    if (wanted[z]) planes.push_back(int(z));
  for (size_t y = 0; y < my; ++y)
    if (wanted_y[y]) ys.push_back(int(y));
  if (order == Order::automatic) {
    // Points copied in and out per non-zero x column: z first reads Y0·Z0 and writes Y0·Pz, then
    // reads Y0·Pz and writes the rows; y first reads Y0·Z0 and writes Py·Z0, then reads Py·Z0 and
    // writes the rows. (Each pass also transforms every column it reads: the same ranking.)
    const size_t y0 = nonzero_index_[1].size(), z0 = nonzero_index_[2].size();
    const size_t z_first = y0 * z0 + y0 * mz + planes.size() * my,
                 y_first = y0 * z0 + z0 * my + ys.size() * mz;
    order = rows && y_first < z_first ? Order::y_first : Order::z_first;
  }
  if (order == Order::y_first) {
    pass_y_first(wanted_y, source);
    pass_z_after_y(ys, rows);
  } else {
    pass_z(wanted, source);
    pass_y(planes, rows);
  }
  pass_x(row_list);
}

namespace {

// Zeroes the `zero` ranges of `columns` columns of length `len`, one after another in `buf`. A pass
// does it once per thread before its pieces: the copies in write only the non-zero ranges and the
// transforms run out of place (FFTW preserves a complex out-of-place input), so they stay zero.
void zero_columns(cfloat* buf, size_t len, size_t columns,
                  const std::vector<PrunedFft3::Range>& zero) {
  for (size_t c = 0; c < columns; ++c)
    for (const PrunedFft3::Range& r : zero)
      std::fill_n(buf + c * len + size_t(r.first), size_t(r.count), cfloat());
}

// One piece of a y or z pass: `count` ≤ `tile` adjacent columns from `base`, element i of column c
// at base[i·stride + c]. The elements in the `nonzero` ranges are read, the rest of each buffer
// column is zero already (zero_columns); each column is transformed contiguously in the buffer
// ([column][i]: see plan_columns), and element i is written back where keep(i). The copy in moves
// 4 elements of a column at a time.
// With a FirstPassSource (source_axis ≠ 0) the piece's input comes from it instead of base.
template <class Keep>
void transform_piece(const core::fftw::Plan& plan, int n, int tile,
                     const std::vector<PrunedFft3::Range>& nonzero, cfloat* base, size_t stride,
                     size_t count, cfloat* buf, cfloat* res, const Keep& keep,
                     const FirstPassSource* source = nullptr, int source_axis = 0, int other = 0,
                     size_t first = 0) {
  const size_t len = size_t(n);
  if (count < size_t(tile))
    std::fill(buf + count * len, buf + size_t(tile) * len, cfloat());  // unused columns
  if (source)
    source->fill(source_axis, other, first, count, buf, len);
  else
    for (const PrunedFft3::Range& r : nonzero) {
      size_t i = size_t(r.first);
      const size_t end = i + size_t(r.count);
      for (; i + 4 <= end; i += 4) {
        const cfloat *s0 = base + i * stride, *s1 = s0 + stride, *s2 = s1 + stride,
                     *s3 = s2 + stride;
        for (size_t c = 0; c < count; ++c) {
          cfloat* d = buf + c * len + i;
          d[0] = s0[c];
          d[1] = s1[c];
          d[2] = s2[c];
          d[3] = s3[c];
        }
      }
      for (; i < end; ++i) {
        const cfloat* src = base + i * stride;
        for (size_t c = 0; c < count; ++c) buf[c * len + i] = src[c];
      }
    }
  plan.execute(buf, res);
  for (int i = 0; i < n; ++i)
    if (keep(i)) {
      cfloat* dst = base + size_t(i) * stride;
      for (size_t c = 0; c < count; ++c) dst[c] = res[c * len + size_t(i)];
    }
}

}  // namespace

// z: pieces of ≤ kTile adjacent non-zero (x, y) columns; only the non-zero z planes are read and
// only the wanted ones written back.
void PrunedFft3::pass_z(const std::vector<std::uint8_t>& planes,
                        const FirstPassSource* source) const {
  const size_t plane = size_t(px_) * size_t(m_[1]) * size_t(b_), row = size_t(px_) * size_t(b_);
  parallel_slices(int(z_tiles_.size()), threads_, [&](int t, int b, int e) {
    cfloat *buf = buffers_[2 * size_t(t)], *res = buffers_[2 * size_t(t) + 1];
    zero_columns(buf, size_t(m_[2]), kTile, zero_[2]);
    for (int piece = b; piece < e; ++piece) {
      const Tile& tile = z_tiles_[size_t(piece)];
      transform_piece(
          plan_z_, m_[2], kTile, nonzero_[2], grid_ + tile.first, plane, tile.count, buf, res,
          [&](int z) { return planes[size_t(z)] != 0; }, source, 2, int(tile.first / row),
          tile.first % row);
    }
  });
}

// y: per wanted plane, pieces of ≤ kTile adjacent non-zero x columns; the non-zero y rows are read,
// the wanted ones written back.
void PrunedFft3::pass_y(const std::vector<int>& planes, const std::uint8_t* rows) const {
  const size_t row = size_t(px_) * size_t(b_), plane = row * size_t(m_[1]), my = size_t(m_[1]);
  const size_t tiles = y_tiles_.size();
  parallel_slices(int(tiles * planes.size()), threads_, [&](int t, int b, int e) {
    cfloat *buf = buffers_[2 * size_t(t)], *res = buffers_[2 * size_t(t) + 1];
    zero_columns(buf, size_t(m_[1]), kTile, zero_[1]);
    for (int piece = b; piece < e; ++piece) {
      const size_t z = size_t(planes[size_t(piece) / tiles]);
      const Tile& tile = y_tiles_[size_t(piece) % tiles];
      transform_piece(plan_y_, m_[1], kTile, nonzero_[1], grid_ + z * plane + tile.first, row,
                      tile.count, buf, res,
                      [&](int y) { return !rows || rows[size_t(y) + my * z]; });
    }
  });
}

// y first: per non-zero z plane, pieces of ≤ kTile adjacent non-zero x columns; the non-zero y rows
// are read, the wanted y values written back.
void PrunedFft3::pass_y_first(const std::vector<std::uint8_t>& ys_wanted,
                              const FirstPassSource* source) const {
  const size_t row = size_t(px_) * size_t(b_), plane = row * size_t(m_[1]);
  const size_t tiles = y_tiles_.size();
  const std::vector<int>& zs = nonzero_index_[2];
  parallel_slices(int(tiles * zs.size()), threads_, [&](int t, int b, int e) {
    cfloat *buf = buffers_[2 * size_t(t)], *res = buffers_[2 * size_t(t) + 1];
    zero_columns(buf, size_t(m_[1]), kTile, zero_[1]);
    for (int piece = b; piece < e; ++piece) {
      const size_t z = size_t(zs[size_t(piece) / tiles]);
      const Tile& tile = y_tiles_[size_t(piece) % tiles];
      transform_piece(
          plan_y_, m_[1], kTile, nonzero_[1], grid_ + z * plane + tile.first, row, tile.count, buf,
          res, [&](int y) { return ys_wanted[size_t(y)] != 0; }, source, 1, int(z), tile.first);
    }
  });
}

// z after y: per wanted y value, pieces of ≤ kTile adjacent non-zero x columns; the non-zero z
// planes are read, the marked rows written back.
void PrunedFft3::pass_z_after_y(const std::vector<int>& ys, const std::uint8_t* rows) const {
  const size_t row = size_t(px_) * size_t(b_), plane = row * size_t(m_[1]), my = size_t(m_[1]);
  const size_t tiles = y_tiles_.size();
  parallel_slices(int(tiles * ys.size()), threads_, [&](int t, int b, int e) {
    cfloat *buf = buffers_[2 * size_t(t)], *res = buffers_[2 * size_t(t) + 1];
    zero_columns(buf, size_t(m_[2]), kTile, zero_[2]);
    for (int piece = b; piece < e; ++piece) {
      const size_t y = size_t(ys[size_t(piece) / tiles]);
      const Tile& tile = y_tiles_[size_t(piece) % tiles];
      transform_piece(plan_z_, m_[2], kTile, nonzero_[2], grid_ + y * row + tile.first, plane,
                      tile.count, buf, res,
                      [&](int z) { return !rows || rows[y + my * size_t(z)]; });
    }
  });
}

// x: every wanted row, its non-zero x ranges read, all of it written. Each basis of the row is
// transformed on its own, contiguous at a 64-byte-aligned offset of the buffer (x_stride_), with
// the one plan for a single transform: so a basis's arithmetic does not depend on how many bases
// the chunk interleaves (the chunk layouts stay bit-identical), and FFTW's contiguous plans are the
// fast ones.
void PrunedFft3::pass_x(const std::vector<int>& rows) const {
  const size_t B = size_t(b_), row = size_t(px_) * B, mx = size_t(m_[0]), ld = x_stride_;
  parallel_slices(int(rows.size()), threads_, [&](int t, int b, int e) {
    cfloat *buf = buffers_[2 * size_t(t)], *res = buffers_[2 * size_t(t) + 1];
    zero_columns(buf, ld, B, zero_[0]);
    for (int r = b; r < e; ++r) {
      cfloat* src = grid_ + size_t(rows[size_t(r)]) * row;  // row index y + My·z
      for (const Range& x : nonzero_[0])
        for (size_t i = size_t(x.first), end = i + size_t(x.count); i < end; ++i)
          for (size_t j = 0; j < B; ++j) buf[j * ld + i] = src[i * B + j];
      for (size_t j = 0; j < B; ++j) plan_x_.execute(buf + j * ld, res + j * ld);
      for (size_t i = 0; i < mx; ++i)
        for (size_t j = 0; j < B; ++j) src[i * B + j] = res[j * ld + i];
    }
  });
}

}  // namespace pmc::seqsim::detail
