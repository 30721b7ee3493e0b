// Partial-volume rasterisation. The grid is cut into 8³-voxel blocks; each block only tests the
// primitives whose bounding boxes reach it, so a voxel never scans the whole primitive list.
// Blocks are handed to std::threads through an atomic counter; each voxel is computed by exactly
// one thread from its own sub-samples, so results do not depend on the thread count.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <thread>

#include "pmc/core/error.hpp"
#include "pmc/core/limits.hpp"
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
  double inv_min_semi;        // 1 / smallest semi-axis
  std::array<int, 3> lo, hi;  // inclusive voxel index range that can touch the primitive
};

enum class Mode { kValue, kLabelValue, kLabel, kShares };

std::array<int, 3> block_counts(const Grid3& g) {
  return {(g.n[0] + kBlock - 1) / kBlock, (g.n[1] + kBlock - 1) / kBlock,
          (g.n[2] + kBlock - 1) / kBlock};
}

std::vector<FastPrim> prepare(const Phantom& p, const Grid3& g) {
  // Voxel index of a point: u = diag(1/h)·Dᵀ·(x − origin) (direction columns are orthonormal).
  const Eigen::Matrix3d to_index =
      g.spacing_mm.cwiseInverse().asDiagonal() * g.direction.transpose();
  std::vector<FastPrim> out;
  for (const auto& prim : p.primitives) {
    FastPrim f{
        (prim.semi_axes_mm.cwiseInverse().asDiagonal() * prim.R_object_from_local.transpose()),
        prim.centre_mm,
        prim.kind,
        prim.tissue,
        prim.amplitude,
        1.0 / prim.semi_axes_mm.minCoeff(),
        {},
        {}};
    const Eigen::AlignedBox3d box = prim.bounds_mm();
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
    for (int c = 0; c < 8; ++c) {
      const Eigen::Vector3d idx =
          to_index * (box.corner(Eigen::AlignedBox3d::CornerType(c)) - g.origin_mm);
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
  TissueShares* out_shares = nullptr;               // Mode::kShares
  std::array<Eigen::Vector3d, 8> corner_offsets{};  // voxel centre → its 8 corners (mm)
  double voxel_radius_mm = 0;

  void set_voxel_geometry() {
    for (int c = 0; c < 8; ++c)
      corner_offsets[std::size_t(c)] =
          grid.position_mm((c & 1) ? 0.5 : -0.5, (c & 2) ? 0.5 : -0.5, (c & 4) ? 0.5 : -0.5) -
          grid.origin_mm;
    voxel_radius_mm = 0.5 * grid.spacing_mm.norm() * 1.000001;
  }
};

// What a block needs: the primitives that cut through it (ascending painter order) and what the
// sub-samples get where none of them hits. Convex primitives that contain all 8 corners of the
// block contain the whole block: for painter phantoms the last such one hides everything before
// it, for additive ones it adds a constant. Primitives whose unit-space distance rules out any
// contact are dropped.
struct BlockPlan {
  std::vector<const FastPrim*> cand;
  int base_label = 0;
  double base_sum = 0;
};

bool textured(const Job& job, int label) {
  const Phantom& p = job.phantom;
  return job.with_texture && p.pd_texture && (p.texture_tissue < 0 || p.texture_tissue == label);
}

enum class Relation { kOutside, kInside, kCrossing };

Relation relation(const FastPrim& f, const std::array<Eigen::Vector3d, 8>& corners,
                  const Eigen::Vector3d& centre, double radius_mm) {
  // A ball of radius r maps into a ball of radius r·max(1/a) in unit coordinates.
  const Eigen::Vector3d u = f.to_unit * (centre - f.centre);
  const double ru = radius_mm * f.inv_min_semi;
  const double d = f.kind == ShapeKind::kEllipsoid ? u.norm() - 1
                   : f.kind == ShapeKind::kBox
                       ? u.cwiseAbs().maxCoeff() - 1
                       : std::max(std::hypot(u.x(), u.y()) - 1, std::abs(u.z()) - 1);
  if (d > ru) return Relation::kOutside;
  for (const auto& c : corners)
    if (!inside(f, c)) return Relation::kCrossing;
  return Relation::kInside;
}

void classify(const Job& job, const FastPrim& f, const std::array<Eigen::Vector3d, 8>& corners,
              const Eigen::Vector3d& centre, double radius, BlockPlan& plan) {
  const bool sum_mode = job.mode == Mode::kValue && job.phantom.additive;
  const Relation rel = relation(f, corners, centre, radius);
  if (rel == Relation::kOutside) return;
  // Tissue shares of an additive phantom: every primitive that reaches the voxel is sampled, so
  // each tissue's part is counted (no base sum across tissues).
  const bool shares_additive = job.mode == Mode::kShares && job.phantom.additive;
  if (rel == Relation::kInside && !shares_additive && sum_mode && !textured(job, f.tissue)) {
    plan.base_sum += f.amplitude * (*job.values)[std::size_t(f.tissue)];
  } else if (rel == Relation::kInside && !shares_additive && !sum_mode) {
    plan.cand.clear();
    plan.base_label = f.tissue;
  } else {
    plan.cand.push_back(&f);
  }
}

void plan_block(const Job& job, const std::array<int, 6>& r, BlockPlan& plan) {
  const Grid3& g = job.grid;
  std::array<Eigen::Vector3d, 8> corners;
  for (int c = 0; c < 8; ++c)
    corners[std::size_t(c)] =
        g.position_mm((c & 1) ? r[1] + 0.5 : r[0] - 0.5, (c & 2) ? r[3] + 0.5 : r[2] - 0.5,
                      (c & 4) ? r[5] + 0.5 : r[4] - 0.5);
  const Eigen::Vector3d centre = 0.5 * (corners[0] + corners[7]);
  const double radius = 0.5 * (corners[7] - corners[0]).norm() * 1.000001;
  plan.cand.clear();
  plan.base_label = 0;
  plan.base_sum = 0;
  for (const auto& f : job.prims) {
    if (f.lo[0] > r[1] || f.hi[0] < r[0] || f.lo[1] > r[3] || f.hi[1] < r[2] || f.lo[2] > r[5] ||
        f.hi[2] < r[4])
      continue;
    classify(job, f, corners, centre, radius, plan);
  }
}

// The same refinement for one voxel of a block that primitives cross: most candidates of the
// block miss or swallow any single voxel, so sub-samples only test the few that cut it.
void plan_voxel(const Job& job, const BlockPlan& block, const Eigen::Vector3d& centre,
                BlockPlan& voxel) {
  std::array<Eigen::Vector3d, 8> corners;
  for (std::size_t c = 0; c < 8; ++c) corners[c] = centre + job.corner_offsets[c];
  voxel.cand.clear();
  voxel.base_label = block.base_label;
  voxel.base_sum = block.base_sum;
  for (const FastPrim* f : block.cand)
    classify(job, *f, corners, centre, job.voxel_radius_mm, voxel);
}

bool uniform(const Job& job, const BlockPlan& plan) {
  const bool sum_mode = job.mode == Mode::kValue && job.phantom.additive;
  if (job.mode == Mode::kShares) return plan.cand.empty();
  return plan.cand.empty() &&
         (job.mode == Mode::kLabel || sum_mode || !textured(job, plan.base_label));
}

double uniform_value(const Job& job, const BlockPlan& plan) {
  if (job.mode == Mode::kValue && job.phantom.additive) return plan.base_sum;
  return job.values ? (*job.values)[std::size_t(plan.base_label)] : 0.0;
}

// Value (and label) of one sub-sample.
double sample(const Job& job, const BlockPlan& plan, const Eigen::Vector3d& x, int* label) {
  if (job.mode == Mode::kValue && job.phantom.additive) {
    double sum = plan.base_sum;
    for (const FastPrim* f : plan.cand) {
      if (!inside(*f, x)) continue;
      const double v = f->amplitude * (*job.values)[std::size_t(f->tissue)];
      sum += textured(job, f->tissue) ? v * job.phantom.pd_texture(x) : v;
    }
    return sum;
  }
  int l = plan.base_label;
  for (auto it = plan.cand.rbegin(); it != plan.cand.rend(); ++it)
    if (inside(**it, x)) {
      l = (*it)->tissue;
      break;
    }
  *label = l;
  if (job.mode == Mode::kLabel) return 0;
  const double v = (*job.values)[std::size_t(l)];
  return textured(job, l) ? v * job.phantom.pd_texture(x) : v;
}

// Mode::kShares: one sub-sample's value per tissue into acc.
void sample_shares(const Job& job, const BlockPlan& plan, const Eigen::Vector3d& x,
                   std::vector<double>& acc) {
  const std::vector<double>& values = *job.values;
  if (job.phantom.additive) {
    for (const FastPrim* f : plan.cand) {
      if (!inside(*f, x)) continue;
      const double v = f->amplitude * values[std::size_t(f->tissue)];
      acc[std::size_t(f->tissue)] += textured(job, f->tissue) ? v * job.phantom.pd_texture(x) : v;
    }
    return;
  }
  int l = plan.base_label;
  for (auto it = plan.cand.rbegin(); it != plan.cand.rend(); ++it)
    if (inside(**it, x)) {
      l = (*it)->tissue;
      break;
    }
  const double v = values[std::size_t(l)];
  acc[std::size_t(l)] += textured(job, l) ? v * job.phantom.pd_texture(x) : v;
}

TissueShares shares_of(const std::vector<double>& acc) {
  TissueShares out{{0, 0}, 1.0f};
  double total = 0, best = 0, second = 0;
  for (std::size_t t = 0; t < acc.size(); ++t) {
    total += acc[t];
    const double a = std::abs(acc[t]);
    if (a > best) {
      second = best, out.tissue[1] = out.tissue[0];
      best = a, out.tissue[0] = std::uint16_t(t);
    } else if (a > second) {
      second = a, out.tissue[1] = std::uint16_t(t);
    }
  }
  if (second == 0) out.tissue[1] = out.tissue[0];
  out.first_share =
      total != 0 && second > 0 ? float(std::clamp(best / std::abs(total), 0.0, 1.0)) : 1.0f;
  return out;
}

void run_block(const Job& job, int bi, int bj, int bk, BlockPlan& plan, BlockPlan& voxel) {
  const Grid3& g = job.grid;
  const int i0 = bi * kBlock, j0 = bj * kBlock, k0 = bk * kBlock;
  const int i1 = std::min(g.n[0], i0 + kBlock) - 1, j1 = std::min(g.n[1], j0 + kBlock) - 1,
            k1 = std::min(g.n[2], k0 + kBlock) - 1;
  plan_block(job, {i0, i1, j0, j1, k0, k1}, plan);
  const int ss = job.ss;
  const double inv = 1.0 / (double(ss) * ss * ss);
  const bool block_uniform = uniform(job, plan);
  for (int k = k0; k <= k1; ++k)
    for (int j = j0; j <= j1; ++j)
      for (int i = i0; i <= i1; ++i) {
        const std::size_t idx = g.index(i, j, k);
        const BlockPlan* use = &plan;
        if (!block_uniform && !plan.cand.empty()) {
          plan_voxel(job, plan, g.position_mm(i, j, k), voxel);
          use = &voxel;
        }
        if (block_uniform || uniform(job, *use)) {
          if (job.out_value) job.out_value[idx] = float(uniform_value(job, *use));
          if (job.out_label) job.out_label[idx] = use->base_label;
          if (job.out_shares) {
            const auto t = std::uint16_t(job.phantom.additive ? 0 : use->base_label);
            job.out_shares[idx] = {{t, t}, 1.0f};
          }
          continue;
        }
        if (job.mode == Mode::kShares) {
          std::vector<double> acc(job.values->size(), 0.0);
          for (int c = 0; c < ss; ++c)
            for (int b = 0; b < ss; ++b)
              for (int a = 0; a < ss; ++a)
                sample_shares(job, *use,
                              g.position_mm(i + (a + 0.5) / ss - 0.5, j + (b + 0.5) / ss - 0.5,
                                            k + (c + 0.5) / ss - 0.5),
                              acc);
          job.out_shares[idx] = shares_of(acc);
          continue;
        }
        double acc = 0;
        int label = 0;
        for (int c = 0; c < ss; ++c)
          for (int b = 0; b < ss; ++b)
            for (int a = 0; a < ss; ++a) {
              const double off_a = (a + 0.5) / ss - 0.5, off_b = (b + 0.5) / ss - 0.5,
                           off_c = (c + 0.5) / ss - 0.5;
              acc += sample(job, *use, g.position_mm(i + off_a, j + off_b, k + off_c), &label);
            }
        if (job.out_value) job.out_value[idx] = float(acc * inv);
        if (job.out_label) job.out_label[idx] = label;
      }
}

void run(Job& job) {
  job.set_voxel_geometry();
  const auto nb = block_counts(job.grid);
  const int total = nb[0] * nb[1] * nb[2];
  std::atomic<int> next{0};
  auto worker = [&] {
    BlockPlan plan, voxel;
    for (int b = next++; b < total; b = next++)
      run_block(job, b % nb[0], (b / nb[0]) % nb[1], b / (nb[0] * nb[1]), plan, voxel);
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
      throw bad_input("rasterize: grid n=" + std::to_string(g.n[std::size_t(a)]) +
                      " spacing_mm=" + std::to_string(g.spacing_mm[a]) + " on axis " +
                      std::to_string(a) + " must be > 0");
  if (supersample < 1 || supersample > core::kMaxRasterSupersample)
    throw bad_input("rasterize: supersample=" + std::to_string(supersample) + " must be in " +
                    core::range_text(core::kMaxRasterSupersample));
}

}  // namespace

std::vector<float> rasterize(const Phantom& p, const Grid3& grid,
                             const std::vector<double>& tissue_values, int supersample,
                             bool with_texture) {
  check_grid(grid, supersample);
  if (tissue_values.size() < p.tissues.size())
    throw internal_error("rasterize: tissue_values has " + std::to_string(tissue_values.size()) +
                         " entries, expected " + std::to_string(p.tissues.size()));
  std::vector<float> out(grid.size());
  Job job{
      p,          grid,   &tissue_values, supersample, with_texture, Mode::kValue, prepare(p, grid),
      out.data(), nullptr};
  run(job);
  return out;
}

std::vector<TissueShares> rasterize_shares(const Phantom& p, const Grid3& grid,
                                           const std::vector<double>& tissue_values,
                                           int supersample, bool with_texture) {
  check_grid(grid, supersample);
  if (tissue_values.size() < p.tissues.size())
    throw internal_error("rasterize_shares: tissue_values has " +
                         std::to_string(tissue_values.size()) + " entries, expected " +
                         std::to_string(p.tissues.size()));
  std::vector<TissueShares> out(grid.size());
  Job job{
      p,       grid,    &tissue_values, supersample, with_texture, Mode::kShares, prepare(p, grid),
      nullptr, nullptr, out.data()};
  run(job);
  return out;
}

std::vector<float> rasterize_property(const Phantom& p, const Grid3& grid, TissueProperty what,
                                      int supersample) {
  check_grid(grid, supersample);
  const std::vector<double> values = tissue_property(p, what);
  std::vector<float> out(grid.size());
  Job job{p,          grid,   &values, supersample, false, Mode::kLabelValue, prepare(p, grid),
          out.data(), nullptr};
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
