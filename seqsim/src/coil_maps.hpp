#pragma once
// Receive sensitivities tabulated on a scanner-frame grid and interpolated trilinearly: the
// Biot–Savart loop fields are smooth but costly (elliptic integrals), and every time node needs
// them at every object voxel. Tabulation error is part of what tests/seqsim compares against the
// exact fields (see docs/engine.md for the figure).
#include <Eigen/Core>
#include <complex>
#include <vector>

#include "pmc/phantoms/scanner.hpp"

namespace pmc::seqsim::detail {

class CoilMaps {
 public:
  CoilMaps(const phantoms::ScannerGeometry& scanner, int n_coils, double half_size_mm,
           double spacing_mm, int threads);
  // False when x lies outside the table (the caller evaluates exactly).
  bool lookup(const Eigen::Vector3d& x_mm, int c0, int nc, std::complex<float>* out) const;

 private:
  int n_coils_, n_;
  double half_, h_;
  std::vector<std::complex<float>> table_;  // [((k·n + j)·n + i)·n_coils + c]
};

}  // namespace pmc::seqsim::detail
