// Production path: fine object grid → per pose bin and coil chunk: weighted bases (channels ×
// readout time segments) → one strided FFT → per-line kernel gathers at exact object-frame k.
#include <chrono>
#include <cmath>
#include <memory>

#include "parallel.hpp"
#include "pmc/error.hpp"
#include "pmc/seqsim/fine_object.hpp"
#include "pmc/seqsim/nufft.hpp"
#include "pose_bins.hpp"

namespace pmc::seqsim {

void add_noise(KSpace& ks, double sd, std::uint64_t seed);
double mean_flesh_signal(const VoxelPhysics& physics, const phantoms::Phantom& phantom, const PoseFrame& f);

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

struct Segments {
  std::vector<double> t_s;  // segment times since excitation
  double first = 0, step = 1;
  // Linear interpolation in time: segment index s and weight of s+1.
  void locate(double t, int& s, float& frac) const {
    if (t_s.size() == 1) {
      s = 0;
      frac = 0;
      return;
    }
    const double pos = (t - first) / step;
    s = std::clamp(int(std::floor(pos)), 0, int(t_s.size()) - 2);
    frac = float(pos - s);
  }
};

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

struct Chunk {
  int c0, nc, stride;  // channels [c0, c0+nc), interleave stride nc_max
};

void fill_bases(Nufft3& nufft, const VoxelPhysics& physics, const PoseFrame& f, const Chunk& ch,
                const Segments& seg, int threads) {
  nufft.clear();
  const FineObject& obj = physics.object();
  const auto& g = obj.grid;
  detail::parallel_ranges(int(obj.active.size()), threads, [&](int b, int e) {
    VoxelTerms t;
    for (int a = b; a < e; ++a) {
      const std::uint32_t v = obj.active[size_t(a)];
      physics.terms(v, f, ch.c0, ch.nc, t);
      const int i = int(v % std::uint32_t(g.n[0])), j = int((v / std::uint32_t(g.n[0])) % std::uint32_t(g.n[1])),
                k = int(v / (std::uint32_t(g.n[0]) * std::uint32_t(g.n[1])));
      std::complex<float>* slot = nufft.slot(i, j, k);
      // Segment times are equispaced: one phasor step instead of a polar() per segment and coil.
      const double t0 = seg.t_s[0];
      std::complex<double> w = std::polar(double(t.amp) * std::exp(-(t0 - physics.te_s()) * double(t.decay_per_s)),
                                          -2 * M_PI * double(t.df_hz) * t0);
      const std::complex<double> step = std::polar(std::exp(-seg.step * double(t.decay_per_s)),
                                                    -2 * M_PI * double(t.df_hz) * seg.step);
      w *= double(nufft.deapod(i, j, k));
      for (size_t s = 0; s < seg.t_s.size(); ++s, w *= step) {
        const std::complex<float> wf(w);
        for (int c = 0; c < ch.nc; ++c) slot[s * size_t(ch.stride) + size_t(c)] = t.coil[size_t(c)] * wf;
      }
    }
  });
}

void gather_lines(const Nufft3& nufft, const ScanPlan& plan, const VoxelPhysics& physics, const std::vector<int>& lines,
                  const Chunk& ch, const Segments& seg, int threads, KSpace& out) {
  const Protocol& p = plan.protocol;
  const auto& g = physics.object().grid;
  const Eigen::Vector3d h = g.spacing_mm, centre = g.position_mm(g.n[0] / 2, g.n[1] / 2, g.n[2] / 2);
  const double volume = h.prod();
  const int nro = p.n_readout(), span = seg.t_s.size() > 1 ? 2 : 1, ss = physics.object().supersample;
  detail::parallel_ranges(int(lines.size()), threads, [&](int b, int e) {
    std::vector<std::complex<float>> vals(size_t(span * ch.stride));
    for (int q = b; q < e; ++q) {
      const int li = lines[size_t(q)];
      const LinePlan& l = plan.lines[size_t(li)];
      const PoseFrame f = physics.frame(l.pose);
      const Eigen::Vector3d kl0 = p.k_logical(l.phase, l.partition, 0);
      const Eigen::Vector3d ks0 = l.G * kl0, dks = l.G * (p.k_logical(l.phase, l.partition, 1) - kl0);
      const Eigen::Vector3d ko0 = f.A.transpose() * ks0, dko = f.A.transpose() * dks;
      std::complex<float>* dst = out.line(li);
      for (int n = 0; n < nro; ++n) {
        const Eigen::Vector3d ks = ks0 + n * dks, ko = ko0 + n * dko;
        const double u[3] = {ko.x() * h.x(), ko.y() * h.y(), ko.z() * h.z()};
        const double box = voxel_filter(u, ss);
        const std::complex<double> factor =
            std::polar(volume / box, -2 * M_PI * (ks.dot(f.shift_mm) + ko.dot(centre)));
        int s;
        float frac;
        seg.locate(p.sample_time_s(n), s, frac);
        nufft.interpolate(u, s * ch.stride, span * ch.stride, vals.data());
        for (int c = 0; c < ch.nc; ++c) {
          std::complex<float> v = vals[size_t(c)];
          if (span == 2) v = (1.0f - frac) * v + frac * vals[size_t(ch.stride + c)];
          dst[size_t(ch.c0 + c) * size_t(nro) + size_t(n)] = std::complex<float>(factor * std::complex<double>(v));
        }
      }
    }
  });
}

int channels_of(const EngineOptions& o) {
  if (!o.effects.coils) return 1;
  if (o.n_coils < 1 || o.n_coils > 64)
    throw bad_input("engine: coils=" + std::to_string(o.n_coils) + " must be in 1..64");
  return o.n_coils;
}

void check_options(const EngineOptions& o) {
  if (o.effects.gradnl)
    throw bad_input("effects: gradnl is not implemented in the production engine yet (use the other effects)");
  if (o.effects.noise && !(std::isfinite(o.snr) && o.snr > 0))
    throw bad_input("engine: snr=" + std::to_string(o.snr) + " must be a finite number > 0");
  if (o.readout_segments < 1 || o.readout_segments > 64)
    throw bad_input("engine: readout_segments=" + std::to_string(o.readout_segments) + " must be in 1..64");
  if (!(o.bin_rotation_deg > 0) || !(o.bin_translation_mm > 0))
    throw bad_input("engine: pose-bin widths must be > 0");
  if (o.supersample < 1 || o.supersample > 8)
    throw bad_input("engine: supersample=" + std::to_string(o.supersample) + " must be in 1..8");
}

}  // namespace

KSpace simulate(const ScanPlan& plan, const phantoms::Phantom& phantom, const phantoms::ScannerGeometry& scanner,
                const EngineOptions& o, EngineStats* stats) {
  check_options(o);
  if (plan.lines.empty()) throw bad_input("engine: the scan plan has no lines");
  const Protocol& p = plan.protocol;
  auto say = [&](const std::string& s) {
    if (o.progress) o.progress(s);
  };
  EngineStats st;
  auto t0 = Clock::now();
  const phantoms::Grid3 grid = choose_fine_grid(plan, phantom, o);
  FineObject obj = build_fine_object(plan, phantom, o, grid);
  st.seconds_raster = since(t0);
  const int channels = channels_of(o);
  VoxelPhysics physics(obj, phantom, scanner, p, o.effects, channels, plan.centre_mm, o.coil_table_mm, o.threads);
  st.seconds_raster = since(t0);
  const PoseFrame ref = physics.frame(plan.lines.front().pose);
  obj.df_ref_hz = mean_object_field_hz(obj, ref.b_object, scanner.larmor_hz_per_ppm());
  const Segments seg = make_segments(p, (o.effects.b0 || o.effects.t2star) ? o.readout_segments : 1);
  const auto bins = detail::make_pose_bins(plan, o.bin_rotation_deg, o.bin_translation_mm, o.effects.pose_dependent());

  std::unique_ptr<Nufft3> probe = std::make_unique<Nufft3>(grid.n, 1, o.kernel_width, o.sigma, o.threads);
  const double basis_bytes = double(probe->bytes());
  const auto m = probe->oversampled();
  probe.reset();
  const int per_chunk = std::clamp(int(o.grid_memory_gib * double(1ull << 30) / (basis_bytes * double(seg.t_s.size()))),
                                   1, std::min(channels, 32));
  const int n_chunks = (channels + per_chunk - 1) / per_chunk;
  Nufft3 nufft(grid.n, per_chunk * int(seg.t_s.size()), o.kernel_width, o.sigma, o.threads);
  say("engine: fine grid " + std::to_string(grid.n[0]) + "x" + std::to_string(grid.n[1]) + "x" +
      std::to_string(grid.n[2]) + ", " + std::to_string(bins.size()) + " pose bin(s), " +
      std::to_string(channels) + " channel(s) x " + std::to_string(seg.t_s.size()) + " segment(s) in " +
      std::to_string(n_chunks) + " chunk(s) of " + std::to_string(nufft.bytes() >> 20) + " MiB");

  KSpace ks{p.n_lines(), channels, p.n_readout(), {}, 0};
  ks.data.assign(size_t(ks.n_lines) * size_t(channels) * size_t(ks.n_samples), {});
  for (size_t b = 0; b < bins.size(); ++b) {
    const PoseFrame f = physics.frame(bins[b].centre);
    for (int c = 0; c < n_chunks; ++c) {
      const Chunk ch{c * per_chunk, std::min(per_chunk, channels - c * per_chunk), per_chunk};
      auto t1 = Clock::now();
      fill_bases(nufft, physics, f, ch, seg, o.threads);
      auto t2 = Clock::now();
      nufft.transform();
      auto t3 = Clock::now();
      gather_lines(nufft, plan, physics, bins[b].lines, ch, seg, o.threads, ks);
      st.seconds_fill += std::chrono::duration<double>(t2 - t1).count();
      st.seconds_fft += std::chrono::duration<double>(t3 - t2).count();
      st.seconds_gather += since(t3);
    }
    if (bins.size() > 1 && (b % 16 == 15 || b + 1 == bins.size()))
      say("engine: bin " + std::to_string(b + 1) + "/" + std::to_string(bins.size()));
  }
  if (o.effects.noise) {
    ks.noise_sd = noise_sd_for_snr(p, mean_flesh_signal(physics, phantom, ref), o.snr);
    add_noise(ks, ks.noise_sd, o.seed);
  }
  st.n_bins = int(bins.size());
  st.n_bases = channels * int(seg.t_s.size());
  st.n_chunks = n_chunks;
  st.segments = int(seg.t_s.size());
  st.fine_n = grid.n;
  st.oversampled_n = m;
  st.fine_spacing_mm = grid.spacing_mm;
  say("engine: raster+maps " + std::to_string(st.seconds_raster) + " s, fill " + std::to_string(st.seconds_fill) +
      " s, fft " + std::to_string(st.seconds_fft) + " s, gather " + std::to_string(st.seconds_gather) + " s");
  if (stats) *stats = st;
  return ks;
}

}  // namespace pmc::seqsim
