#include "node_work.hpp"

#include <array>
#include <climits>
#include <complex>
#include <string>

#include "parallel.hpp"
#include "pmc/core/error.hpp"

namespace pmc::seqsim::detail {

Segments make_segments(const Protocol& p, int count) {
  Segments seg;
  const double t0 = p.sample_time_s(0), t1 = p.sample_time_s(p.n_readout() - 1);
  if (count <= 1) {
    seg.t_s = {p.te_ms * 1e-3};
    return seg;
  }
  seg.first = t0;
  seg.step = (t1 - t0) / (count - 1);
  for (int s = 0; s < count; ++s) seg.t_s.push_back(t0 + s * seg.step);
  return seg;
}

}  // namespace pmc::seqsim::detail

namespace pmc::seqsim {

// Coils a chunk holds at most: a sample's gather reads the chunk's coils at the 2 readout segments
// around it, ≤ 64 interleaved values (Nufft3::interpolate's accumulators).
constexpr int kMaxCoilsPerChunk = 32;

ChunkLayout chunk_layout(const std::array<int, 3>& fine_n, const EngineOptions& o, int channels,
                         int segments) {
  const std::array<int, 3> m = Nufft3::oversampled_size(
      fine_n, o.accuracy.sigma, o.accuracy.kernel_width, o.accuracy.fft_table.get());
  const double basis_bytes = 8.0 * m[0] * m[1] * m[2],
               budget = o.resources.grid_memory_gib * double(1ull << 30);
  ChunkLayout lay;
  const int whole_coils = int(budget / (basis_bytes * segments));
  if (whole_coils >= 1 || segments == 1) {
    lay.coils_per_chunk = std::clamp(whole_coils, 1, std::min(channels, kMaxCoilsPerChunk));
    lay.segments_per_chunk = segments;
  } else {  // not even one coil fits: split its segments into as few equal groups as fit
    const int fit = std::max(1, int(budget / basis_bytes));
    lay.segment_chunks = (segments + fit - 1) / fit;
    lay.segments_per_chunk = (segments + lay.segment_chunks - 1) / lay.segment_chunks;
  }
  lay.coil_chunks = (channels + lay.coils_per_chunk - 1) / lay.coils_per_chunk;
  return lay;
}

}  // namespace pmc::seqsim

namespace pmc::seqsim::detail {

std::vector<Chunk> chunks_of(const ChunkLayout& lay, int channels, int segments) {
  std::vector<Chunk> out;
  for (int c0 = 0; c0 < channels; c0 += lay.coils_per_chunk)
    for (int s0 = 0; s0 < segments; s0 += lay.segments_per_chunk)
      out.push_back({c0, std::min(lay.coils_per_chunk, channels - c0), lay.coils_per_chunk, s0,
                     std::min(lay.segments_per_chunk, segments - s0)});
  return out;
}

void node_weights(const Nufft3& nufft, const VoxelPhysics& physics, const PoseFrame& f,
                  int channels, const Segments& seg, int threads, NodeWeights& out,
                  const float* history) {
  const FineObject& obj = physics.object();
  const auto& g = obj.grid;
  const size_t n_vox = obj.active.size(), S = seg.t_s.size();
  out.segments = int(S);
  out.channels = channels;
  out.voxels = n_vox;
  out.phasor.resize(n_vox * S);
  out.coil.resize(n_vox * size_t(channels));
  detail::parallel_ranges(int(n_vox), threads, [&](int b, int e) {
    VoxelTerms t;
    // Decay factors depend on the tissue's T2* alone: kept while consecutive voxels share it.
    float last_decay = -1;
    double decay_t0 = 1, decay_step = 1;
    for (int a = b; a < e; ++a) {
      const std::uint32_t v = obj.active[size_t(a)];
      physics.terms(v, f, 0, channels, t);
      const int i = int(v % std::uint32_t(g.n[0])),
                j = int((v / std::uint32_t(g.n[0])) % std::uint32_t(g.n[1])),
                k = int(v / (std::uint32_t(g.n[0]) * std::uint32_t(g.n[1])));
      // Segment times are equispaced: one phasor step instead of a polar() per segment and coil.
      const double t0 = seg.t_s[0];
      if (t.decay_per_s != last_decay) {
        last_decay = t.decay_per_s;
        decay_t0 = std::exp(-(t0 - physics.te_s()) * double(t.decay_per_s));
        decay_step = std::exp(-seg.step * double(t.decay_per_s));
      }
      // The off-resonance phases in float (≤ 1e-6 rad at the phases here; the double sincos was
      // 10 % of a fig9 scan's profile).
      float s0, c0, s1, c1;
      sincosf(float(-2 * M_PI * double(t.df_hz) * t0), &s0, &c0);
      sincosf(float(-2 * M_PI * double(t.df_hz) * seg.step), &s1, &c1);
      const double amp = history ? double(t.amp) * double(history[a]) : double(t.amp);
      std::complex<double> w = amp * decay_t0 * std::complex<double>(c0, s0);
      const std::complex<double> step = decay_step * std::complex<double>(c1, s1);
      w *= double(nufft.deapod(i, j, k));
      for (size_t s = 0; s < S; ++s, w *= step)
        out.phasor[size_t(a) * S + s] = std::complex<float>(w);
      for (int c = 0; c < channels; ++c)
        out.coil[size_t(a) * size_t(channels) + size_t(c)] = t.coil[size_t(c)];
    }
  });
}

void dense_index(const FineObject& obj, std::vector<std::int32_t>& dense) {
  if (obj.grid.size() > size_t(INT32_MAX))
    throw runtime_failure("engine: fine grid " + std::to_string(obj.grid.n[0]) + "x" +
                          std::to_string(obj.grid.n[1]) + "x" + std::to_string(obj.grid.n[2]) +
                          " has more voxels than 32-bit voxel indices hold");
  dense.assign(obj.grid.size(), -1);
  for (size_t a = 0; a < obj.active.size(); ++a) dense[obj.active[a]] = std::int32_t(a);
}

NodeSource::NodeSource(const NodeWeights& w, const Chunk& ch,
                       const std::vector<std::int32_t>& dense, const std::array<int, 3>& n,
                       const std::array<int, 3>& m, int bases)
    : w_(w), ch_(ch), dense_(dense), n_(n), m_(m), bases_(bases) {}

bool NodeSource::fill(int axis, int other, size_t first, size_t count, std::complex<float>* buf,
                      size_t len) const {
  // The grid's offsets and row are oversampled indices: to fine ones.
  const int fixed = axis == 1 ? (other + n_[2] / 2) % m_[2] : (other + n_[1] / 2) % m_[1];
  return columns(axis, fixed, first, count, true, buf, len);
}

bool NodeSource::fill_fine(int axis, int fixed, size_t first, size_t count,
                           std::complex<float>* buf, size_t len) const {
  return columns(axis, fixed, first, count, false, buf, len);
}

bool NodeSource::columns(int axis, int fixed, size_t first, size_t count, bool oversampled_x,
                         std::complex<float>* buf, size_t len) const {
  const int nx = n_[0], ny = n_[1];
  const size_t C = size_t(w_.channels), S = size_t(w_.segments);
  // The columns in runs of one x (interleaved bases of a point are adjacent): per run its fine x,
  // per column its coil and segment, or a coil of −1 for a chunk's unused slot (zero).
  struct Run {
    int i, c0, c1;
  };
  Run runs[64];
  int n_runs = 0, col_c[64], col_s[64];
  for (size_t c = 0; c < count; ++c) {
    const size_t off = first + c, b = off % size_t(bases_);
    const int x = int(off / size_t(bases_)), i = oversampled_x ? (x + nx / 2) % m_[0] : x;
    const int s_local = int(b) / ch_.stride, cc = int(b) % ch_.stride;
    col_c[c] = cc < ch_.nc && s_local < ch_.ns ? ch_.c0 + cc : -1;
    col_s[c] = ch_.s0 + s_local;
    if (n_runs == 0 || runs[n_runs - 1].i != i) runs[n_runs++] = {i, int(c), int(c)};
    runs[n_runs - 1].c1 = int(c) + 1;
  }
  const std::complex<float>* coil = w_.coil.data();
  const std::complex<float>* phasor = w_.phasor.data();
  const std::int32_t* dense = dense_.data();
  // axis 1: columns along y in the plane at fine z = fixed; axis 2: along z in the row at fine y =
  // fixed.
  const int n_along = axis == 1 ? ny : n_[2], m_along = axis == 1 ? m_[1] : m_[2];
  bool any = false;
  for (int e = 0; e < n_along; ++e) {
    const size_t row = axis == 1 ? size_t(nx) * (size_t(e) + size_t(ny) * size_t(fixed))
                                 : size_t(nx) * (size_t(fixed) + size_t(ny) * size_t(e));
    std::complex<float>* dst = buf + size_t((e - n_along / 2 + m_along) % m_along);
    for (int r = 0; r < n_runs; ++r) {
      const std::int32_t a = dense[row + size_t(runs[r].i)];
      if (a < 0) {
        for (int c = runs[r].c0; c < runs[r].c1; ++c) dst[size_t(c) * len] = std::complex<float>();
        continue;
      }
      any = true;
      const std::complex<float>* u = coil + size_t(a) * C;
      const std::complex<float>* q = phasor + size_t(a) * S;
      for (int c = runs[r].c0; c < runs[r].c1; ++c) {
        if (col_c[c] < 0) {
          dst[size_t(c) * len] = std::complex<float>();
          continue;
        }
        const std::complex<float> uc = u[col_c[c]], qs = q[col_s[c]];
        dst[size_t(c) * len] = {uc.real() * qs.real() - uc.imag() * qs.imag(),
                                uc.real() * qs.imag() + uc.imag() * qs.real()};
      }
    }
  }
  return any;
}

bool readout_along_x(const Protocol& p, const LinePlan& l) {
  // A as VoxelPhysics::frame computes it.
  return along_x(line_k(p, l, l.pose.q_scanner_from_object.normalized().toRotationMatrix()).dko);
}

// Same object-frame k per sample as gather_lines (the marks must match the taps it reads).
std::vector<std::uint8_t> rows_read(const Nufft3& nufft, const ScanPlan& plan,
                                    const VoxelPhysics& physics,
                                    const std::vector<LineWeight>& lines) {
  const Protocol& p = plan.protocol;
  const Eigen::Vector3d h = physics.object().grid.spacing_mm;
  std::vector<std::uint8_t> rows(size_t(nufft.oversampled()[1]) * size_t(nufft.oversampled()[2]),
                                 0);
  for (const LineWeight& lw : lines) {
    const LinePlan& l = plan.lines[size_t(lw.line)];
    const LineK k = line_k(p, l, physics.frame(l.pose).A);
    const Eigen::Vector3d &ko0 = k.ko0, &dko = k.dko;
    std::array<int, 2> last{INT_MIN, INT_MIN};
    for (int n = 0; n < p.n_readout(); ++n) {
      const Eigen::Vector3d ko = ko0 + n * dko;
      const double u[3] = {ko.x() * h.x(), ko.y() * h.y(), ko.z() * h.z()};
      const std::array<int, 2> taps = nufft.first_row_taps(u);
      if (taps != last)
        nufft.mark_rows(taps, rows.data());  // consecutive samples mostly share their rows
      last = taps;
    }
  }
  return rows;
}

namespace {

// How a chunk takes part in a sample between segments s and s+1 (Segments::locate).
enum class Part { none, whole, carry_out, carry_in };

Part part_of(const Chunk& ch, int s, int span) {
  if (s >= ch.s0 && s + span <= ch.s0 + ch.ns) return Part::whole;
  if (span == 2 && s == ch.s0 + ch.ns - 1) return Part::carry_out;  // s+1 is the next chunk's
  if (span == 2 && s == ch.s0 - 1) return Part::carry_in;
  return Part::none;
}

// The x taps of the samples this chunk takes part in, contracted over the line's (y, z) taps.
// False when the chunk takes no sample of the line.
bool contract_x_line(const Nufft3& nufft, const Protocol& p, const Segments& seg, const Chunk& ch,
                     int span, const Eigen::Vector3d& ko0, const Eigen::Vector3d& dko,
                     const Eigen::Vector3d& h, Nufft3::XLine& out) {
  int lo = INT_MAX, hi = INT_MIN;
  for (int n = 0; n < p.n_readout(); ++n) {
    int s;
    float frac;
    seg.locate(p.sample_time_s(n), s, frac);
    if (part_of(ch, s, span) == Part::none) continue;
    const int first = nufft.first_x_tap((ko0.x() + n * dko.x()) * h.x());
    lo = std::min(lo, first);
    hi = std::max(hi, first);
  }
  if (lo > hi) return false;
  nufft.contract_yz(ko0.y() * h.y(), ko0.z() * h.z(), lo, hi - lo + nufft.width(), out);
  return true;
}

}  // namespace

void gather_lines(const Nufft3& nufft, const ScanPlan& plan, const VoxelPhysics& physics,
                  const LineWeight* lines, int n_lines, const Chunk& ch, const Segments& seg,
                  int threads, KSpace& out, std::complex<float>* carry) {
  const Protocol& p = plan.protocol;
  const auto& g = physics.object().grid;
  const Eigen::Vector3d h = g.spacing_mm;
  const int nro = p.n_readout(), span = seg.t_s.size() > 1 ? 2 : 1;
  detail::parallel_ranges(n_lines, threads, [&](int b, int e) {
    std::vector<std::complex<float>> vals(size_t(span * ch.stride));
    Nufft3::XLine xline;
    for (int q = b; q < e; ++q) {
      const int li = lines[q].line;
      const double weight = lines[q].weight;
      const LinePlan& l = plan.lines[size_t(li)];
      const PoseFrame f = physics.line_frame(l);
      const LineK k = line_k(p, l, f.A);
      const Eigen::Vector3d &ko0 = k.ko0, &dko = k.dko;
      std::complex<float>* dst = out.line(li);
      std::complex<float>* kept =
          carry ? carry + size_t(q) * size_t(nro) * size_t(ch.stride) : nullptr;
      // A readout exactly along the object's x axis shares its (y, z) taps: contract them once.
      const bool contracted =
          along_x(dko) && contract_x_line(nufft, p, seg, ch, span, ko0, dko, h, xline);
      auto interpolate = [&](const double u[3], int b0, int count, std::complex<float>* to) {
        if (contracted)
          nufft.interpolate_x(xline, u[0], b0, count, to);
        else
          nufft.interpolate(u, b0, count, to);
      };
      LineFactor factor_of = line_factor(k, f, physics.object(), weight);
      auto sample = [&](int n) {
        int s;
        float frac;
        seg.locate(p.sample_time_s(n), s, frac);
        const Part part = part_of(ch, s, span);
        if (part == Part::none) return;
        const Eigen::Vector3d ko = ko0 + n * dko;
        const double u[3] = {ko.x() * h.x(), ko.y() * h.y(), ko.z() * h.z()};
        if (part == Part::carry_out) {
          interpolate(u, (s - ch.s0) * ch.stride, ch.nc, kept + size_t(n) * size_t(ch.stride));
          return;
        }
        const std::complex<double> factor = factor_of.at(u);
        if (part == Part::whole)
          interpolate(u, (s - ch.s0) * ch.stride, span * ch.stride, vals.data());
        else
          interpolate(u, 0, ch.nc,
                      vals.data() + ch.stride);  // segment s+1 = s0, where whole has it
        for (int c = 0; c < ch.nc; ++c) {
          const std::complex<float> v0 = part == Part::whole
                                             ? vals[size_t(c)]
                                             : kept[size_t(n) * size_t(ch.stride) + size_t(c)];
          accumulate_sample(
              dst[size_t(ch.c0 + c) * size_t(nro) + size_t(n)], factor,
              blend_segments(v0, span == 2 ? vals[size_t(ch.stride + c)] : v0, frac, span));
        }
      };
      for (int n = 0; n < nro; ++n) {
        sample(n);
        factor_of.advance();
      }
    }
  });
}

}  // namespace pmc::seqsim::detail
