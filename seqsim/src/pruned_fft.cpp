#include "pruned_fft.hpp"

#include <fftw3.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <mutex>

#include "parallel.hpp"
#include "pmc/error.hpp"

namespace pmc::seqsim::detail {
namespace {

using cfloat = std::complex<float>;

fftwf_complex* fc(cfloat* p) { return reinterpret_cast<fftwf_complex*>(p); }

// Plans a batch of `howmany` transforms of length n at stride `howmany` (a [n][howmany] buffer),
// the layout every pass works in. The y and z passes run out of place: in place, FFTW copies every
// batch through a buffer of its own (fftwf_cpy2d, 12 % of a moving fig9 scan's CPU in perf).
void* plan_batch(int n, int howmany, cfloat* in, cfloat* out) {
  const fftwf_iodim dim{n, howmany, howmany}, vec{howmany, 1, 1};
  fftwf_plan p = fftwf_plan_guru_dft(1, &dim, 1, &vec, fc(in), fc(out), FFTW_FORWARD, FFTW_ESTIMATE);
  if (!p) throw runtime_failure("nufft: FFTW could not plan a pass of the oversampled grid");
  return p;
}

// Plans made in its scope are single-threaded; the planner's setting is restored after.
struct SingleThreadedPlanner {
  const int before = fftwf_planner_nthreads();
  SingleThreadedPlanner() {
    if (before > 1) fftwf_plan_with_nthreads(1);  // > 1 only after fftwf_init_threads
  }
  ~SingleThreadedPlanner() {
    if (before > 1) fftwf_plan_with_nthreads(before);
  }
  SingleThreadedPlanner(const SingleThreadedPlanner&) = delete;
  SingleThreadedPlanner& operator=(const SingleThreadedPlanner&) = delete;
};

void run(void* plan, cfloat* in, cfloat* out) {
  fftwf_execute_dft(static_cast<fftwf_plan>(plan), fc(in), fc(out));
}

}  // namespace

std::mutex& fftw_planner_mutex() {
  static std::mutex m;
  return m;
}

PrunedFft3::PrunedFft3(cfloat* grid, std::array<int, 3> n, std::array<int, 3> m, int n_bases, int threads)
    : grid_(grid), n_(n), m_(m), b_(n_bases), threads_(std::max(1, threads)) {
  for (size_t a = 0; a < 3; ++a) {
    nonzero_[a].push_back({0, n[a] - n[a] / 2});
    if (n[a] / 2 > 0) nonzero_[a].push_back({m[a] - n[a] / 2, n[a] / 2});
    for (const Range& r : nonzero_[a])
      for (int i = r.first; i < r.first + r.count; ++i) nonzero_index_[a].push_back(i);
  }
  const size_t B = size_t(b_);
  for (const Range& r : nonzero_[0])
    for (size_t c = size_t(r.first) * B, end = size_t(r.first + r.count) * B; c < end; c += kTile)
      y_tiles_.push_back({c, std::min<size_t>(kTile, end - c)});
  for (int y : nonzero_index_[1])
    for (const Tile& t : y_tiles_) z_tiles_.push_back({size_t(y) * size_t(m[0]) * B + t.first, t.count});
  const size_t words = std::max({size_t(m[0]) * size_t(b_), size_t(m[1]) * kTile, size_t(m[2]) * kTile});
  for (int t = 0; t < 2 * threads_; ++t) {  // per thread: input, output
    buffers_.push_back(static_cast<cfloat*>(fftwf_malloc(words * sizeof(cfloat))));
    if (!buffers_.back()) throw runtime_failure("nufft: cannot allocate the FFT pass buffers");
  }
  std::lock_guard<std::mutex> lock(fftw_planner_mutex());
  // Single-threaded plans: each pass already runs on `threads` workers. The planner's thread count
  // is global, and recon sets it to 2 for its own transforms (fft_plan.cpp): planned after a recon,
  // these small batch plans split every execute over FFTW's threads as well — in `reproduce`, every
  // scan after the first spent ≈ 1.8× the FFT CPU and made ≈ 25 M context switches.
  const SingleThreadedPlanner single;
  // fftwf_malloc: every buffer has the same alignment, so the plans serve every thread's pair.
  // x stays in place: its batch is the chunk's B bases, and FFTW's out-of-place plans for B = 1 and
  // B > 1 round differently, which would make the k-space depend on the chunk layout (chunks_test).
  plan_x_ = plan_batch(m[0], b_, buffers_[0], buffers_[0]);
  plan_y_ = plan_batch(m[1], kTile, buffers_[0], buffers_[1]);
  plan_z_ = plan_batch(m[2], kTile, buffers_[0], buffers_[1]);
}

PrunedFft3::~PrunedFft3() {
  {
    std::lock_guard<std::mutex> lock(fftw_planner_mutex());
    for (void* p : {plan_x_, plan_y_, plan_z_})
      if (p) fftwf_destroy_plan(static_cast<fftwf_plan>(p));
  }
  for (cfloat* b : buffers_) fftwf_free(b);
}

std::string PrunedFft3::describe() const {
  std::string out;
  for (void* p : {plan_x_, plan_y_, plan_z_}) {
    char* text = fftwf_sprint_plan(static_cast<fftwf_plan>(p));
    if (text) out += std::string(text) + "\n";
    std::free(text);
  }
  return out;
}

void PrunedFft3::clear_fine() {
  const size_t B = size_t(b_), sy = size_t(m_[0]) * B, sz = sy * size_t(m_[1]);
  for (int k : nonzero_index_[2])
    for (int j : nonzero_index_[1])
      for (const Range& r : nonzero_[0])
        std::memset(static_cast<void*>(grid_ + size_t(k) * sz + size_t(j) * sy + size_t(r.first) * B), 0,
                    size_t(r.count) * B * sizeof(cfloat));
}

void PrunedFft3::execute(const std::uint8_t* rows, Order order) const {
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
    const size_t z_first = y0 * z0 + y0 * mz + planes.size() * my, y_first = y0 * z0 + z0 * my + ys.size() * mz;
    order = rows && y_first < z_first ? Order::y_first : Order::z_first;
  }
  if (order == Order::y_first) {
    pass_y_first(wanted_y);
    pass_z_after_y(ys, rows);
  } else {
    pass_z(wanted);
    pass_y(planes, rows);
  }
  pass_x(row_list);
}

// z: pieces of ≤ kTile adjacent non-zero (x, y) columns; only the non-zero z planes are read and
// only the wanted ones written back.
void PrunedFft3::pass_z(const std::vector<std::uint8_t>& planes) const {
  const size_t plane = size_t(m_[0]) * size_t(m_[1]) * size_t(b_);
  parallel_slices(int(z_tiles_.size()), threads_, [&](int t, int b, int e) {
    cfloat *buf = buffers_[2 * size_t(t)], *res = buffers_[2 * size_t(t) + 1];
    for (int piece = b; piece < e; ++piece) {
      const Tile& tile = z_tiles_[size_t(piece)];
      std::fill(buf, buf + size_t(m_[2]) * kTile, cfloat());
      for (int z : nonzero_index_[2])
        std::memcpy(static_cast<void*>(buf + size_t(z) * kTile), grid_ + size_t(z) * plane + tile.first,
                    tile.count * sizeof(cfloat));
      run(plan_z_, buf, res);
      for (size_t z = 0; z < size_t(m_[2]); ++z)
        if (planes[z])
          std::memcpy(static_cast<void*>(grid_ + z * plane + tile.first), res + z * kTile, tile.count * sizeof(cfloat));
    }
  });
}

// y: per wanted plane, pieces of ≤ kTile adjacent non-zero x columns; the non-zero y rows are read,
// the wanted ones written back.
void PrunedFft3::pass_y(const std::vector<int>& planes, const std::uint8_t* rows) const {
  const size_t row = size_t(m_[0]) * size_t(b_), plane = row * size_t(m_[1]), my = size_t(m_[1]);
  const size_t tiles = y_tiles_.size();
  parallel_slices(int(tiles * planes.size()), threads_, [&](int t, int b, int e) {
    cfloat *buf = buffers_[2 * size_t(t)], *res = buffers_[2 * size_t(t) + 1];
    for (int piece = b; piece < e; ++piece) {
      const size_t z = size_t(planes[size_t(piece) / tiles]);
      const Tile& tile = y_tiles_[size_t(piece) % tiles];
      cfloat* base = grid_ + z * plane + tile.first;
      std::fill(buf, buf + my * kTile, cfloat());
      for (int y : nonzero_index_[1])
        std::memcpy(static_cast<void*>(buf + size_t(y) * kTile), base + size_t(y) * row, tile.count * sizeof(cfloat));
      run(plan_y_, buf, res);
      for (size_t y = 0; y < my; ++y)
        if (!rows || rows[y + my * z])
          std::memcpy(static_cast<void*>(base + y * row), res + y * kTile, tile.count * sizeof(cfloat));
    }
  });
}

// y first: per non-zero z plane, pieces of ≤ kTile adjacent non-zero x columns; the non-zero y rows
// are read, the wanted y values written back.
void PrunedFft3::pass_y_first(const std::vector<std::uint8_t>& ys_wanted) const {
  const size_t row = size_t(m_[0]) * size_t(b_), plane = row * size_t(m_[1]), my = size_t(m_[1]);
  const size_t tiles = y_tiles_.size();
  const std::vector<int>& zs = nonzero_index_[2];
  parallel_slices(int(tiles * zs.size()), threads_, [&](int t, int b, int e) {
    cfloat *buf = buffers_[2 * size_t(t)], *res = buffers_[2 * size_t(t) + 1];
    for (int piece = b; piece < e; ++piece) {
      const size_t z = size_t(zs[size_t(piece) / tiles]);
      const Tile& tile = y_tiles_[size_t(piece) % tiles];
      cfloat* base = grid_ + z * plane + tile.first;
      std::fill(buf, buf + my * kTile, cfloat());
      for (int y : nonzero_index_[1])
        std::memcpy(static_cast<void*>(buf + size_t(y) * kTile), base + size_t(y) * row, tile.count * sizeof(cfloat));
      run(plan_y_, buf, res);
      for (size_t y = 0; y < my; ++y)
        if (ys_wanted[y])
          std::memcpy(static_cast<void*>(base + y * row), res + y * kTile, tile.count * sizeof(cfloat));
    }
  });
}

// z after y: per wanted y value, pieces of ≤ kTile adjacent non-zero x columns; the non-zero z
// planes are read, the marked rows written back.
void PrunedFft3::pass_z_after_y(const std::vector<int>& ys, const std::uint8_t* rows) const {
  const size_t row = size_t(m_[0]) * size_t(b_), plane = row * size_t(m_[1]), my = size_t(m_[1]);
  const size_t tiles = y_tiles_.size();
  parallel_slices(int(tiles * ys.size()), threads_, [&](int t, int b, int e) {
    cfloat *buf = buffers_[2 * size_t(t)], *res = buffers_[2 * size_t(t) + 1];
    for (int piece = b; piece < e; ++piece) {
      const size_t y = size_t(ys[size_t(piece) / tiles]);
      const Tile& tile = y_tiles_[size_t(piece) % tiles];
      cfloat* base = grid_ + y * row + tile.first;
      std::fill(buf, buf + size_t(m_[2]) * kTile, cfloat());
      for (int z : nonzero_index_[2])
        std::memcpy(static_cast<void*>(buf + size_t(z) * kTile), base + size_t(z) * plane, tile.count * sizeof(cfloat));
      run(plan_z_, buf, res);
      for (size_t z = 0; z < size_t(m_[2]); ++z)
        if (!rows || rows[y + my * z])
          std::memcpy(static_cast<void*>(base + z * plane), res + z * kTile, tile.count * sizeof(cfloat));
    }
  });
}

// x: every wanted row, its non-zero x ranges read, all of it written.
void PrunedFft3::pass_x(const std::vector<int>& rows) const {
  const size_t B = size_t(b_), row = size_t(m_[0]) * B;
  parallel_slices(int(rows.size()), threads_, [&](int t, int b, int e) {
    cfloat* buf = buffers_[2 * size_t(t)];
    for (int r = b; r < e; ++r) {
      cfloat* src = grid_ + size_t(rows[size_t(r)]) * row;  // row index y + My·z
      std::fill(buf, buf + row, cfloat());
      for (const Range& x : nonzero_[0])
        std::memcpy(static_cast<void*>(buf + size_t(x.first) * B), src + size_t(x.first) * B,
                    size_t(x.count) * B * sizeof(cfloat));
      run(plan_x_, buf, buf);
      std::memcpy(static_cast<void*>(src), buf, row * sizeof(cfloat));
    }
  });
}

}  // namespace pmc::seqsim::detail
