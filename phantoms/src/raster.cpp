// Partial-volume rasterisation. The grid is cut into 8³-voxel blocks; each block only tests the
// primitives whose bounding boxes reach it, so a voxel never scans the whole primitive list.
// Blocks are handed to std::threads through an atomic counter; each voxel is computed by exactly
// one thread from its own sub-samples, so results do not depend on the thread count.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <thread>

#include "pmc/error.hpp"
#include "shapes.hpp"

namespace pmc::phantoms {
namespace {

constexpr int kBlock = 8;

struct FastPrim {
  Eigen::Matrix3d to_unit;  // diag(1/a)·Rᵀ
  Eigen::Vector3d centre;
  ShapeKind kind;
  int tissue;
  double amplitude;
  std::array<int, 3> lo, hi;  // inclusive voxel index range that can touch the primitive
};

enum class Mode { kValue, kLabelValue, kLabel };

std::array<int, 3> block_counts(const Grid3& g) {
  return {(g.n[0] + kBlock - 1) / kBlock, (g.n[1] + kBlock - 1) / kBlock, (g.n[2] + kBlock - 1) / kBlock};
}

std::vector<FastPrim> prepare(const Phantom& p, const Grid3& g) {
  // Voxel index of a point: u = diag(1/h)·Dᵀ·(x − origin) (direction columns are orthonormal).
  const Eigen::Matrix3d to_index = g.spacing_mm.cwiseInverse().asDiagonal() * g.direction.transpose();
  std::vector<FastPrim> out;
  for (const auto& prim : p.primitives) {
    FastPrim f{(prim.semi_axes_mm.cwiseInverse().asDiagonal() * prim.R_object_from_local.transpose()),
               prim.centre_mm, prim.kind, prim.tissue, prim.amplitude, {}, {}};
    const Eigen::AlignedBox3d box = prim.bounds_mm();
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
    for (int c = 0; c < 8; ++c) {
      const Eigen::Vector3d idx = to_index * (box.corner(Eigen::AlignedBox3d::CornerType(c)) - g.origin_mm);
      lo = lo.cwiseMin(idx);
      hi = hi.cwiseMax(idx);
    }
    bool empty = false;
    for (int a = 0; a < 3; ++a) {
      // Sub-samples reach ±0.5 voxel from a centre.
      f.lo[std::size_t(a)] = std::max(0, int(std::floor(lo[a] - 0.5)));
      f.hi[std::size_t(a)] = std::min(g.n[std::size_t(a)] - 1, int(std::ceil(hi[a] + 0.5)));
      empty = empty || f.lo[std::size_t(a)] > f.hi[std::size_t(a)];
    }
    if (!empty) out.push_back(f);
  }
  return out;
}

inline bool inside(const FastPrim& f, const Eigen::Vector3d& x) {
  return unit_contains(f.kind, f.to_unit * (x - f.centre));
}

struct Job {
  const Phantom& phantom;
  const Grid3& grid;
  const std::vector<double>* values;
  int ss;
  bool with_texture;
  Mode mode;
  std::vector<FastPrim> prims;
  float* out_value = nullptr;
  int* out_label = nullptr;
};

// Value or label of one sub-sample given the block's candidate list (ascending primitive order).
double sample(const Job& job, const std::vector<const FastPrim*>& cand, const Eigen::Vector3d& x, int* label) {
  const Phantom& p = job.phantom;
  if (job.mode == Mode::kValue && p.additive) {
    double sum = 0;
    for (const FastPrim* f : cand) {
      if (!inside(*f, x)) continue;
      double v = f->amplitude * (*job.values)[std::size_t(f->tissue)];
      if (job.with_texture && p.pd_texture && (p.texture_tissue < 0 || p.texture_tissue == f->tissue))
        v *= p.pd_texture(x);
      sum += v;
    }
    return sum;
  }
  int l = 0;
  for (auto it = cand.rbegin(); it != cand.rend(); ++it)
    if (inside(**it, x)) {
      l = (*it)->tissue;
      break;
    }
  if (label) *label = l;
  if (job.mode == Mode::kLabel) return 0;
  double v = (*job.values)[std::size_t(l)];
  if (job.with_texture && p.pd_texture && (p.texture_tissue < 0 || p.texture_tissue == l)) v *= p.pd_texture(x);
  return v;
}

void run_block(const Job& job, int bi, int bj, int bk, std::vector<const FastPrim*>& cand) {
  const Grid3& g = job.grid;
  const int i0 = bi * kBlock, j0 = bj * kBlock, k0 = bk * kBlock;
  const int i1 = std::min(g.n[0], i0 + kBlock) - 1, j1 = std::min(g.n[1], j0 + kBlock) - 1,
            k1 = std::min(g.n[2], k0 + kBlock) - 1;
  cand.clear();
  for (const auto& f : job.prims)
    if (f.lo[0] <= i1 && f.hi[0] >= i0 && f.lo[1] <= j1 && f.hi[1] >= j0 && f.lo[2] <= k1 && f.hi[2] >= k0)
      cand.push_back(&f);
  const int ss = job.ss;
  const double inv = 1.0 / (double(ss) * ss * ss);
  const bool sum_mode = job.mode == Mode::kValue && job.phantom.additive;
  const float background = (sum_mode || !job.values) ? 0.0f : float((*job.values)[0]);
  for (int k = k0; k <= k1; ++k)
    for (int j = j0; j <= j1; ++j)
      for (int i = i0; i <= i1; ++i) {
        const std::size_t idx = g.index(i, j, k);
        if (cand.empty()) {
          if (job.out_value) job.out_value[idx] = background;
          if (job.out_label) job.out_label[idx] = 0;
          continue;
        }
        double acc = 0;
        int label = 0;
        for (int c = 0; c < ss; ++c)
          for (int b = 0; b < ss; ++b)
            for (int a = 0; a < ss; ++a) {
              const double off_a = (a + 0.5) / ss - 0.5, off_b = (b + 0.5) / ss - 0.5, off_c = (c + 0.5) / ss - 0.5;
              acc += sample(job, cand, g.position_mm(i + off_a, j + off_b, k + off_c), &label);
            }
        if (job.out_value) job.out_value[idx] = float(acc * inv);
        if (job.out_label) job.out_label[idx] = label;
      }
}

void run(const Job& job) {
  const auto nb = block_counts(job.grid);
  const int total = nb[0] * nb[1] * nb[2];
  std::atomic<int> next{0};
  auto worker = [&] {
    std::vector<const FastPrim*> cand;
    for (int b = next++; b < total; b = next++)
      run_block(job, b % nb[0], (b / nb[0]) % nb[1], b / (nb[0] * nb[1]), cand);
  };
  const unsigned hw = std::max(1u, std::thread::hardware_concurrency());
  const unsigned n_threads = std::min<unsigned>(hw, unsigned(std::max(1, total)));
  std::vector<std::thread> pool;
  for (unsigned t = 1; t < n_threads; ++t) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();
}

void check_grid(const Grid3& g, int supersample) {
  for (int a = 0; a < 3; ++a)
    if (g.n[std::size_t(a)] <= 0 || !(g.spacing_mm[a] > 0))
      throw bad_input("rasterize: grid n=" + std::to_string(g.n[std::size_t(a)]) + " spacing_mm=" +
                      std::to_string(g.spacing_mm[a]) + " on axis " + std::to_string(a) + " must be > 0");
  if (supersample < 1 || supersample > 16)
    throw bad_input("rasterize: supersample=" + std::to_string(supersample) + " must be in 1..16");
}

}  // namespace

std::vector<float> rasterize(const Phantom& p, const Grid3& grid, const std::vector<double>& tissue_values,
                             int supersample, bool with_texture) {
  check_grid(grid, supersample);
  if (tissue_values.size() < p.tissues.size())
    throw bad_input("rasterize: tissue_values has " + std::to_string(tissue_values.size()) + " entries, expected " +
                    std::to_string(p.tissues.size()));
  std::vector<float> out(grid.size());
  Job job{p, grid, &tissue_values, supersample, with_texture, Mode::kValue, prepare(p, grid), out.data(), nullptr};
  run(job);
  return out;
}

std::vector<float> rasterize_property(const Phantom& p, const Grid3& grid, TissueProperty what, int supersample) {
  check_grid(grid, supersample);
  const std::vector<double> values = tissue_property(p, what);
  std::vector<float> out(grid.size());
  Job job{p, grid, &values, supersample, false, Mode::kLabelValue, prepare(p, grid), out.data(), nullptr};
  run(job);
  return out;
}

std::vector<int> rasterize_labels(const Phantom& p, const Grid3& grid) {
  check_grid(grid, 1);
  std::vector<int> out(grid.size());
  Job job{p, grid, nullptr, 1, false, Mode::kLabel, prepare(p, grid), nullptr, out.data()};
  run(job);
  return out;
}

}  // namespace pmc::phantoms
