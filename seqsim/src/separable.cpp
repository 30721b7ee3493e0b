#include "separable.hpp"

#include <fftw3.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <numeric>
#include <string>

#include "parallel.hpp"
#include "pmc/core/error.hpp"
#include "pmc/core/huge_pages.hpp"
#include "pruned_fft.hpp"
#include "stage.hpp"

namespace pmc::seqsim::detail {
namespace {

using cfloat = std::complex<float>;
using core::huge_rounded;
constexpr int kCols = 32;         // columns per y or z piece (the plans' fixed batch)
constexpr double kAlong = 1e-10;  // |dk_O,y|, |dk_O,z| relative to |dk_O|: along x
constexpr double kSameU =
    1e-11;  // u values (cycles per fine sample) closer than this share their taps

// W wrapped tap indices and weights of one u on one axis.
struct Taps {
  int index[16];
  float w[16];
};
Taps taps_of(const Nufft3& nufft, int axis, double u) {
  Taps t{};
  const int m = nufft.oversampled()[size_t(axis)], first = nufft.taps(axis, u, t.w);
  for (int q = 0; q < nufft.width(); ++q) t.index[q] = ((first + q) % m + m) % m;
  return t;
}

// Fine index i of an axis of n points ↦ its oversampled index (as Nufft3::point).
inline int wrap_index(int i, int n, int m) { return (i - n / 2 + m) % m; }

}  // namespace

bool lines_along_object_x(const std::vector<const ScanPlan*>& plans) {
  for (const ScanPlan* plan : plans)
    for (const LinePlan& l : plan->lines) {
      // A as VoxelPhysics::frame computes it.
      const Eigen::Vector3d dko =
          line_k(plan->protocol, l, l.pose.q_scanner_from_object.normalized().toRotationMatrix())
              .dko;
      const double tol = kAlong * dko.norm();
      if (!(std::abs(dko.y()) <= tol && std::abs(dko.z()) <= tol)) return false;
    }
  return true;
}

struct SeparableNode::Impl {
  const Nufft3& nufft;
  int channels, segments, threads;
  const Segments& seg;
  double budget_bytes;
  std::array<int, 3> n{}, m{};
  size_t ldx = 0;  // per basis in the x pass's buffers: Mx rounded up to 8 (64-byte aligned rows)
  core::fftw::Plan plan_x, plan_y, plan_z;
  std::vector<cfloat*> buffers;  // per thread: input, output
  // The y pass's and the z pass's results. Kept from node to node and grown without copying, on
  // huge pages: a std::vector growing to a node's 100–200 MB copied and faulted it in page by page,
  // 0.2–0.4 s a node (docs/performance.md).
  struct Buffer {
    cfloat* p = nullptr;
    size_t capacity = 0;
    ~Buffer() { core::free_huge(p); }
    cfloat* reserve(size_t n) {
      if (n > capacity) {
        core::free_huge(p);
        const size_t bytes = huge_rounded(std::max(n, capacity + capacity / 2) * sizeof(cfloat));
        p = static_cast<cfloat*>(core::try_allocate_huge(bytes));
        capacity = 0;
        if (!p)
          throw runtime_failure("engine: cannot allocate " + std::to_string(bytes >> 20) +
                                " MiB for the separable passes");
        capacity = bytes / sizeof(cfloat);
      }
      return p;
    }
  };
  Buffer t1, t2;

  Impl(const Nufft3& nu, int ch, const Segments& sg, double gib, int th)
      : nufft(nu),
        channels(ch),
        segments(int(sg.t_s.size())),
        threads(std::max(1, th)),
        seg(sg),
        budget_bytes(gib * double(1ull << 30)),
        n(nu.n()),
        m(nu.oversampled()) {
    ldx = (size_t(m[0]) + 7) / 8 * 8;
    const size_t words = std::max({size_t(kCols) * size_t(m[1]), size_t(kCols) * size_t(m[2]),
                                   ldx * size_t(channels * segments)});
    for (int t = 0; t < 2 * threads; ++t) {
      buffers.push_back(static_cast<cfloat*>(fftwf_malloc(words * sizeof(cfloat))));
      if (!buffers.back())
        throw runtime_failure("engine: cannot allocate the separable path's FFT buffers");
      std::fill_n(buffers.back(), words, cfloat());
    }
    plan_x = plan_contiguous(m[0], 1, buffers[0], buffers[1]);
    plan_y = plan_contiguous(m[1], kCols, buffers[0], buffers[1]);
    plan_z = plan_contiguous(m[2], kCols, buffers[0], buffers[1]);
  }
  ~Impl() {
    for (core::fftw::Plan* p : {&plan_x, &plan_y, &plan_z}) p->reset();
    for (cfloat* b : buffers) fftwf_free(b);
  }
  // Coils per group (all segments) whose T1 and T2 fit the budget, for a node of n_y distinct u_y
  // and n_pairs distinct (u_y, u_z).
  int coils_per_group(size_t n_y, size_t n_pairs) const {
    const double per_coil =
        8.0 * double(segments) * double(n[0]) * (double(n_y) * double(n[2]) + double(n_pairs));
    return std::clamp(int(budget_bytes / per_coil), 1, channels);
  }
};

SeparableNode::SeparableNode(const Nufft3& nufft, int channels, const Segments& seg,
                             double memory_gib, int threads)
    : impl_(std::make_unique<Impl>(nufft, channels, seg, memory_gib, threads)) {}

SeparableNode::~SeparableNode() = default;

bool SeparableNode::run(const std::vector<Target>& targets, const VoxelPhysics& physics,
                        const NodeWeights& w, const std::vector<std::int32_t>& dense_of_object,
                        const std::vector<LineWeight>& lines, size_t block, EngineStats& st,
                        const std::function<bool(int)>& block_done) {
  Impl& d = *impl_;
  const Nufft3& nufft = d.nufft;
  const int W = nufft.width(), S = d.segments;
  const int nx = d.n[0], nz = d.n[2], Mx = d.m[0], My = d.m[1], Mz = d.m[2];
  const FineObject& obj = physics.object();
  const Eigen::Vector3d h = obj.grid.spacing_mm;

  // The node's (u_y, u_z) per line and target, clustered into y slots and, per slot, (y, z) pairs.
  struct Ref {
    int target, q;
    double uy, uz;
    int pair = 0;
  };
  std::vector<Ref> refs;
  refs.reserve(lines.size() * targets.size());
  for (size_t q = 0; q < lines.size(); ++q)
    for (size_t t = 0; t < targets.size(); ++t) {
      const ScanPlan& plan = *targets[t].plan;
      const LinePlan& l = plan.lines[size_t(lines[q].line)];
      const LineK k = line_k(plan.protocol, l, physics.frame(l.pose).A);
      const Eigen::Vector3d mid =
          k.ko0 + 0.5 * plan.protocol.n_readout() * k.dko;  // y, z fixed to ~1e-10
      refs.push_back({int(t), int(q), mid.y() * h.y(), mid.z() * h.z()});
    }
  std::vector<size_t> order(refs.size());
  std::iota(order.begin(), order.end(), size_t(0));
  std::sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    return refs[a].uy < refs[b].uy || (refs[a].uy == refs[b].uy && refs[a].uz < refs[b].uz);
  });
  std::vector<Taps> y_taps, z_taps;
  std::vector<size_t> slot_pairs{0};  // pairs of slot s: [slot_pairs[s], slot_pairs[s+1])
  {
    double slot_u = 0;
    size_t i = 0;
    while (i < order.size()) {  // one y slot: the run of u_y within kSameU of its first
      slot_u = refs[order[i]].uy;
      size_t j = i;
      while (j < order.size() && refs[order[j]].uy - slot_u <= kSameU) ++j;
      y_taps.push_back(taps_of(nufft, 1, slot_u));
      std::sort(order.begin() + std::ptrdiff_t(i), order.begin() + std::ptrdiff_t(j),
                [&](size_t a, size_t b) { return refs[a].uz < refs[b].uz; });
      for (size_t k = i; k < j;) {
        const double pair_u = refs[order[k]].uz;
        const int pair = int(z_taps.size());
        z_taps.push_back(taps_of(nufft, 2, pair_u));
        for (; k < j && refs[order[k]].uz - pair_u <= kSameU; ++k) {
          refs[order[k]].pair = pair;
        }
      }
      slot_pairs.push_back(z_taps.size());
      i = j;
    }
  }
  const size_t n_slots = y_taps.size(), n_pairs = z_taps.size();

  const int group = d.coils_per_group(n_slots, n_pairs);
  for (int c0 = 0; c0 < d.channels; c0 += group) {
    const int nc = std::min(group, d.channels - c0), nb = nc * S;
    const bool last_group = c0 + nc >= d.channels;
    const size_t cols = size_t(nx) * size_t(nb);  // (x, basis) columns of a plane, basis fastest
    const int pieces = int((cols + kCols - 1) / kCols);
    cfloat* const t1 = d.t1.reserve(n_slots * size_t(nz) * cols);  // every value is written below
    cfloat* const t2 = d.t2.reserve(n_pairs * cols);
    {
      // y: per z plane and piece of kCols (x, basis) columns, filled from the node's weights
      // (NodeSource), then the FFT and the W taps at each u_y.
      Stage stage(st.seconds_fft, st.cpu_fft);
      parallel_slices(nz * pieces, d.threads, [&](int t, int b, int e) {
        cfloat *in = d.buffers[2 * size_t(t)], *out = d.buffers[2 * size_t(t) + 1];
        std::fill_n(in, size_t(kCols) * size_t(My),
                    cfloat());  // the zero part of every column stays zero
        // A group is the chunk of its coils × every segment: basis s·nc + c, as the 3D path's
        // chunks.
        const Chunk group_chunk{c0, nc, nc, 0, S};
        const NodeSource source(w, group_chunk, dense_of_object, d.n, d.m, nb);
        for (int item = b; item < e; ++item) {
          const int z = item / pieces;
          const size_t c_first = size_t(item % pieces) * kCols,
                       count = std::min<size_t>(kCols, cols - c_first);
          if (!source.fill_fine(1, z, c_first, count, in, size_t(My))) {  // empty: zero in t1
            for (size_t slot = 0; slot < n_slots; ++slot)
              std::fill_n(t1 + (slot * size_t(nz) + size_t(z)) * cols + c_first, count, cfloat());
            continue;
          }
          d.plan_y.execute(in, out);
          for (size_t slot = 0; slot < n_slots; ++slot) {
            const Taps& tp = y_taps[slot];
            cfloat* to = t1 + (slot * size_t(nz) + size_t(z)) * cols + c_first;
            for (size_t j = 0; j < count; ++j) {
              const cfloat* src = out + j * size_t(My);
              cfloat acc{};
              for (int q = 0; q < W; ++q) acc += tp.w[q] * src[tp.index[q]];
              to[j] = acc;
            }
          }
        }
      });
    }
    {
      // z: per y slot and piece of (x, basis) columns.
      Stage stage(st.seconds_fft, st.cpu_fft);
      parallel_slices(int(n_slots) * pieces, d.threads, [&](int t, int b, int e) {
        cfloat *in = d.buffers[2 * size_t(t)], *out = d.buffers[2 * size_t(t) + 1];
        std::fill_n(in, size_t(kCols) * size_t(Mz), cfloat());
        for (int item = b; item < e; ++item) {
          const size_t slot = size_t(item / pieces);
          const size_t c_first = size_t(item % pieces) * kCols,
                       count = std::min<size_t>(kCols, cols - c_first);
          for (int z = 0; z < nz; ++z) {
            const cfloat* src = t1 + (slot * size_t(nz) + size_t(z)) * cols + c_first;
            const size_t mz = size_t(wrap_index(z, nz, Mz));
            for (size_t c = 0; c < count; ++c) in[c * size_t(Mz) + mz] = src[c];
          }
          d.plan_z.execute(in, out);
          for (size_t pair = slot_pairs[slot]; pair < slot_pairs[slot + 1]; ++pair) {
            const Taps& tp = z_taps[pair];
            cfloat* dst = t2 + pair * cols + c_first;
            for (size_t c = 0; c < count; ++c) {
              const cfloat* col = out + c * size_t(Mz);
              cfloat acc{};
              for (int q = 0; q < W; ++q) acc += tp.w[q] * col[tp.index[q]];
              dst[c] = acc;
            }
          }
        }
      });
    }
    // x: per line (and target) in time order, in blocks after which the last group's lines are
    // final.
    const size_t per_block = last_group ? block * targets.size() : refs.size();
    for (size_t r0 = 0; r0 < refs.size(); r0 += per_block) {
      const size_t r1 = std::min(refs.size(), r0 + per_block);
      {
        Stage stage(st.seconds_gather, st.cpu_gather);
        parallel_slices(int(r1 - r0), d.threads, [&](int t, int b, int e) {
          cfloat *in = d.buffers[2 * size_t(t)], *out = d.buffers[2 * size_t(t) + 1];
          for (int bb = 0; bb < nb; ++bb)
            std::fill_n(in + size_t(bb) * d.ldx, size_t(Mx), cfloat());
          for (int item = b; item < e; ++item) {
            const Ref& ref = refs[r0 + size_t(item)];
            const Target& target = targets[size_t(ref.target)];
            const ScanPlan& plan = *target.plan;
            const Protocol& p = plan.protocol;
            const int li = lines[size_t(ref.q)].line, nro = p.n_readout();
            const double weight = lines[size_t(ref.q)].weight;
            const LinePlan& l = plan.lines[size_t(li)];
            const PoseFrame f = physics.line_frame(l);
            const LineK k = line_k(p, l, f.A);
            const Eigen::Vector3d &ko0 = k.ko0, &dko = k.dko;
            const cfloat* src = t2 + size_t(ref.pair) * cols;
            for (int x = 0; x < nx; ++x) {
              const size_t mx = size_t(wrap_index(x, nx, Mx));
              for (int bb = 0; bb < nb; ++bb)
                in[size_t(bb) * d.ldx + mx] = src[size_t(x) * size_t(nb) + size_t(bb)];
            }
            for (int bb = 0; bb < nb; ++bb)
              d.plan_x.execute(in + size_t(bb) * d.ldx, out + size_t(bb) * d.ldx);
            // The sample's factor, blend and accumulation: the combiner gather_lines uses.
            const int span = S > 1 ? 2 : 1;
            const Eigen::Vector3d u0 = ko0.cwiseProduct(h), du = dko.cwiseProduct(h);
            LineFactor factor_of = line_factor(k, f, obj, weight);
            std::complex<float>* dst = target.ks->line(li);
            for (int smp = 0; smp < nro; ++smp) {
              int s;
              float frac;
              d.seg.locate(p.sample_time_s(smp), s, frac);
              const double ux = (ko0.x() + smp * dko.x()) * h.x(),
                           u[3] = {ux, u0[1] + smp * du[1], u0[2] + smp * du[2]};
              const std::complex<double> factor = factor_of.at(u);
              const Taps tp = taps_of(nufft, 0, ux);
              for (int c = 0; c < nc; ++c) {
                const cfloat* r0p = out + size_t(s * nc + c) * d.ldx;
                cfloat v{}, v1{};
                for (int q = 0; q < W; ++q) v += tp.w[q] * r0p[tp.index[q]];
                if (span == 2) {
                  const cfloat* r1p = out + size_t((s + 1) * nc + c) * d.ldx;
                  for (int q = 0; q < W; ++q) v1 += tp.w[q] * r1p[tp.index[q]];
                }
                accumulate_sample(dst[size_t(c0 + c) * size_t(nro) + size_t(smp)], factor,
                                  blend_segments(v, v1, frac, span));
              }
              factor_of.advance();
            }
          }
        });
      }
      if (!last_group) continue;
      const bool go_on = block_done(lines[size_t(refs[r1 - 1].q)].line);
      if (!go_on && r1 < refs.size()) return false;
    }
  }
  return true;
}

}  // namespace pmc::seqsim::detail
