#include "pmc/phantoms/grid.hpp"

namespace pmc::phantoms {

Grid3 Grid3::centred(std::array<int, 3> n, Eigen::Vector3d spacing_mm, Eigen::Vector3d centre_mm) {
  Grid3 g;
  g.n = n;
  g.spacing_mm = spacing_mm;
  // Integer n/2 so that voxel n/2 sits exactly on the centre (the FFT's centred index convention).
  const Eigen::Vector3d half(n[0] / 2, n[1] / 2, n[2] / 2);
  g.origin_mm = centre_mm - g.direction * spacing_mm.cwiseProduct(half);
  return g;
}

}  // namespace pmc::phantoms
