// Analytic path: exact for additive phantoms with effects off (no grid anywhere).
#include "parallel.hpp"
#include "pmc/core/error.hpp"
#include "pmc/seqsim/engine.hpp"

namespace pmc::seqsim {

KSpace simulate_analytic(const ScanPlan& plan, const phantoms::Phantom& phantom, int threads) {
  if (!phantom.additive)
    throw bad_input("engine: the analytic path needs an additive phantom ('" + phantom.name +
                    "' is not)");
  const Protocol& p = plan.protocol;
  const std::vector<double> values = steady_state_values(phantom, p);
  KSpace ks{p.n_lines(), 1, p.n_readout(), {}, 0, p.n_lines()};
  ks.data.assign(size_t(ks.n_lines) * size_t(ks.n_samples), {});
  const Eigen::Vector3d c = plan.centre_mm;
  detail::parallel_ranges(int(plan.lines.size()), threads, [&](int b, int e) {
    for (int li = b; li < e; ++li) {
      const LinePlan& l = plan.lines[size_t(li)];
      const Eigen::Matrix3d A = l.pose.q_scanner_from_object.normalized().toRotationMatrix();
      const Eigen::Vector3d shift = c - A * c + l.pose.d_mm - l.fov_shift_mm;
      std::complex<float>* dst = ks.line(li);
      for (int n = 0; n < p.n_readout(); ++n) {
        const Eigen::Vector3d ks_ = l.G * p.k_logical(l.phase, l.partition, n);
        const std::complex<double> v = std::polar(1.0, -2 * M_PI * ks_.dot(shift)) *
                                       phantom.fourier(A.transpose() * ks_, values);
        dst[n] = std::complex<float>(v);
      }
    }
  });
  return ks;
}

}  // namespace pmc::seqsim
