// Direct summation over the fine grid: the reference the production path is tested against.
#include "parallel.hpp"
#include "pmc/seqsim/fine_object.hpp"

namespace pmc::seqsim {

KSpace simulate_direct(const ScanPlan& plan, const VoxelPhysics& physics, int threads,
                       const std::vector<float>* history) {
  const Protocol& p = plan.protocol;
  const FineObject& obj = physics.object();
  const auto& g = obj.grid;
  const int nc = physics.n_channels(), nro = p.n_readout();
  KSpace ks{p.n_lines(), nc, nro, {}, 0, p.n_lines()};
  ks.data.assign(size_t(ks.n_lines) * size_t(nc) * size_t(nro), {});
  const Eigen::Vector3d h = g.spacing_mm;
  detail::parallel_ranges(int(plan.lines.size()), threads, [&](int b, int e) {
    VoxelTerms t;
    std::vector<std::complex<double>> acc(size_t(nc * nro));
    for (int li = b; li < e; ++li) {
      const LinePlan& l = plan.lines[size_t(li)];
      const PoseFrame f = physics.line_frame(l);
      std::fill(acc.begin(), acc.end(), std::complex<double>());
      for (size_t a = 0; a < obj.active.size(); ++a) {
        const std::uint32_t v = obj.active[a];
        physics.terms(v, f, 0, nc, t);
        if (history) t.amp *= (*history)[size_t(li) * obj.active.size() + a];
        const int i = int(v % std::uint32_t(g.n[0])),
                  j = int((v / std::uint32_t(g.n[0])) % std::uint32_t(g.n[1])),
                  k = int(v / (std::uint32_t(g.n[0]) * std::uint32_t(g.n[1])));
        // The receive phase of the voxel less the FOV shift's (its slab is in terms()).
        const Eigen::Vector3d x_s =
            f.A * g.position_mm(i, j, k) + f.shift_mm + t.gradnl_mm - f.fov_shift_mm;
        for (int n = 0; n < nro; ++n) {
          const Eigen::Vector3d k_s = l.G * p.k_logical(l.phase, l.partition, n);
          const std::complex<double> e_k = std::polar(1.0, -2 * M_PI * k_s.dot(x_s));
          for (int c = 0; c < nc; ++c)
            acc[size_t(c * nro + n)] +=
                e_k * voxel_weight(t, c, p.sample_time_s(n), physics.te_s());
        }
      }
      std::complex<float>* dst = ks.line(li);
      for (int n = 0; n < nro; ++n) {
        const Eigen::Vector3d k_o = f.A.transpose() * (l.G * p.k_logical(l.phase, l.partition, n));
        const double u[3] = {k_o.x() * h.x(), k_o.y() * h.y(), k_o.z() * h.z()};
        const double box = h.prod() / voxel_filter(u, obj.supersample);
        for (int c = 0; c < nc; ++c)
          dst[size_t(c * nro + n)] = std::complex<float>(acc[size_t(c * nro + n)] * box);
      }
    }
  });
  return ks;
}

}  // namespace pmc::seqsim
