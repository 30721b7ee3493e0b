#include "coil_maps.hpp"

#include <cmath>

#include "parallel.hpp"

namespace pmc::seqsim::detail {

CoilMaps::CoilMaps(const phantoms::ScannerGeometry& scanner, int n_coils, double half_size_mm,
                   double spacing_mm, int threads)
    : n_coils_(n_coils),
      n_(int(std::ceil(2 * half_size_mm / spacing_mm)) + 1),
      half_(half_size_mm),
      h_(spacing_mm) {
  table_.resize(size_t(n_) * size_t(n_) * size_t(n_) * size_t(n_coils));
  parallel_ranges(n_, threads, [&](int k0, int k1) {
    for (int k = k0; k < k1; ++k)
      for (int j = 0; j < n_; ++j)
        for (int i = 0; i < n_; ++i) {
          const Eigen::Vector3d x(-half_ + i * h_, -half_ + j * h_, -half_ + k * h_);
          const size_t base =
              ((size_t(k) * size_t(n_) + size_t(j)) * size_t(n_) + size_t(i)) * size_t(n_coils_);
          for (int c = 0; c < n_coils_; ++c)
            table_[base + size_t(c)] = std::complex<float>(scanner.coil_sensitivity(c, x));
        }
  });
}

bool CoilMaps::lookup(const Eigen::Vector3d& x_mm, int c0, int nc, std::complex<float>* out) const {
  int idx[3];
  float f[3];
  for (int a = 0; a < 3; ++a) {
    const double u = (x_mm[a] + half_) / h_;
    const int i = int(std::floor(u));
    if (i < 0 || i >= n_ - 1) return false;
    idx[a] = i;
    f[a] = float(u - i);
  }
  for (int c = 0; c < nc; ++c) out[c] = 0;
  for (int corner = 0; corner < 8; ++corner) {
    const int dx = corner & 1, dy = (corner >> 1) & 1, dz = corner >> 2;
    const float w = (dx ? f[0] : 1 - f[0]) * (dy ? f[1] : 1 - f[1]) * (dz ? f[2] : 1 - f[2]);
    const size_t base = ((size_t(idx[2] + dz) * size_t(n_) + size_t(idx[1] + dy)) * size_t(n_) +
                         size_t(idx[0] + dx)) *
                        size_t(n_coils_);
    for (int c = 0; c < nc; ++c) out[c] += w * table_[base + size_t(c0 + c)];
  }
  return true;
}

}  // namespace pmc::seqsim::detail
