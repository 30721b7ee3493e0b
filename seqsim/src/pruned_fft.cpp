#include "pruned_fft.hpp"

#include <fftw3.h>

#include <algorithm>
#include <cstring>
#include <mutex>

#include "parallel.hpp"
#include "pmc/error.hpp"

namespace pmc::seqsim::detail {
namespace {

using cfloat = std::complex<float>;

fftwf_complex* fc(cfloat* p) { return reinterpret_cast<fftwf_complex*>(p); }

// Plans a batch of `howmany` contiguous transforms of length n at stride `howmany` (a
// [n][howmany] buffer), the layout every pass works in.
void* plan_batch(int n, int howmany, cfloat* buffer) {
  const fftwf_iodim dim{n, howmany, howmany}, vec{howmany, 1, 1};
  fftwf_plan p = fftwf_plan_guru_dft(1, &dim, 1, &vec, fc(buffer), fc(buffer), FFTW_FORWARD, FFTW_ESTIMATE);
  if (!p) throw runtime_failure("nufft: FFTW could not plan a pass of the oversampled grid");
  return p;
}

void run(void* plan, cfloat* buffer) {
  fftwf_execute_dft(static_cast<fftwf_plan>(plan), fc(buffer), fc(buffer));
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
  const size_t words = std::max({size_t(m[0]) * size_t(b_), size_t(m[1]) * kTile, size_t(m[2]) * kTile});
  for (int t = 0; t < threads_; ++t) {
    buffers_.push_back(static_cast<cfloat*>(fftwf_malloc(words * sizeof(cfloat))));
    if (!buffers_.back()) throw runtime_failure("nufft: cannot allocate the FFT pass buffers");
  }
  std::lock_guard<std::mutex> lock(fftw_planner_mutex());
  plan_x_ = plan_batch(m[0], b_, buffers_[0]);  // fftwf_malloc: every buffer has the same alignment
  plan_y_ = plan_batch(m[1], kTile, buffers_[0]);
  plan_z_ = plan_batch(m[2], kTile, buffers_[0]);
}

PrunedFft3::~PrunedFft3() {
  {
    std::lock_guard<std::mutex> lock(fftw_planner_mutex());
    for (void* p : {plan_x_, plan_y_, plan_z_})
      if (p) fftwf_destroy_plan(static_cast<fftwf_plan>(p));
  }
  for (cfloat* b : buffers_) fftwf_free(b);
}

void PrunedFft3::clear_fine() {
  const size_t B = size_t(b_), sy = size_t(m_[0]) * B, sz = sy * size_t(m_[1]);
  for (int k : nonzero_index_[2])
    for (int j : nonzero_index_[1])
      for (const Range& r : nonzero_[0])
        std::memset(static_cast<void*>(grid_ + size_t(k) * sz + size_t(j) * sy + size_t(r.first) * B), 0,
                    size_t(r.count) * B * sizeof(cfloat));
}

void PrunedFft3::execute() const {
  pass_x();
  pass_y();
  pass_z();
}

void PrunedFft3::pass_x() const {
  const size_t B = size_t(b_), row = size_t(m_[0]) * B, sz = row * size_t(m_[1]);
  const auto &js = nonzero_index_[1], &ks = nonzero_index_[2];
  parallel_slices(int(js.size() * ks.size()), threads_, [&](int t, int b, int e) {
    cfloat* buf = buffers_[size_t(t)];
    for (int r = b; r < e; ++r) {
      cfloat* src = grid_ + size_t(ks[size_t(r) / js.size()]) * sz + size_t(js[size_t(r) % js.size()]) * row;
      std::fill(buf, buf + row, cfloat());
      for (const Range& x : nonzero_[0])
        std::memcpy(static_cast<void*>(buf + size_t(x.first) * B), src + size_t(x.first) * B, size_t(x.count) * B * sizeof(cfloat));
      run(plan_x_, buf);
      std::memcpy(static_cast<void*>(src), buf, row * sizeof(cfloat));
    }
  });
}

// y and z: pieces of kTile adjacent columns; only the non-zero lines along the axis are read.
void PrunedFft3::pass_y() const {
  const size_t columns = size_t(m_[0]) * size_t(b_), sz = columns * size_t(m_[1]);
  const size_t tiles = (columns + kTile - 1) / kTile, planes = nonzero_index_[2].size();
  parallel_slices(int(tiles * planes), threads_, [&](int t, int b, int e) {
    cfloat* buf = buffers_[size_t(t)];
    for (int piece = b; piece < e; ++piece) {
      cfloat* plane = grid_ + size_t(nonzero_index_[2][size_t(piece) / tiles]) * sz;
      const size_t c0 = (size_t(piece) % tiles) * kTile, w = std::min<size_t>(kTile, columns - c0);
      std::fill(buf, buf + size_t(m_[1]) * kTile, cfloat());
      for (int y : nonzero_index_[1])
        std::memcpy(static_cast<void*>(buf + size_t(y) * kTile), plane + size_t(y) * columns + c0, w * sizeof(cfloat));
      run(plan_y_, buf);
      for (size_t y = 0; y < size_t(m_[1]); ++y)
        std::memcpy(static_cast<void*>(plane + y * columns + c0), buf + y * kTile, w * sizeof(cfloat));
    }
  });
}

void PrunedFft3::pass_z() const {
  const size_t columns = size_t(m_[0]) * size_t(m_[1]) * size_t(b_), tiles = (columns + kTile - 1) / kTile;
  parallel_slices(int(tiles), threads_, [&](int t, int b, int e) {
    cfloat* buf = buffers_[size_t(t)];
    for (int piece = b; piece < e; ++piece) {
      const size_t c0 = size_t(piece) * kTile, w = std::min<size_t>(kTile, columns - c0);
      std::fill(buf, buf + size_t(m_[2]) * kTile, cfloat());
      for (int z : nonzero_index_[2])
        std::memcpy(static_cast<void*>(buf + size_t(z) * kTile), grid_ + size_t(z) * columns + c0, w * sizeof(cfloat));
      run(plan_z_, buf);
      for (size_t z = 0; z < size_t(m_[2]); ++z)
        std::memcpy(static_cast<void*>(grid_ + z * columns + c0), buf + z * kTile, w * sizeof(cfloat));
    }
  });
}

}  // namespace pmc::seqsim::detail
