#include "pmc/phantoms/grid.hpp"

namespace pmc::phantoms {

Grid3 Grid3::centred(std::array<int, 3> n, const Eigen::Vector3d& spacing_mm,
                     const Eigen::Vector3d& centre_mm) {
  Grid3 g;
  g.n = n;
  g.spacing_mm = spacing_mm;
  // Integer n/2 so that voxel n/2 sits exactly on the centre (the FFT's centred index convention).
  const std::array<int, 3> c = g.centre_index();
  const Eigen::Vector3d half(c[0], c[1], c[2]);
  g.origin_mm = centre_mm - g.direction * spacing_mm.cwiseProduct(half);
  return g;
}

}  // namespace pmc::phantoms
