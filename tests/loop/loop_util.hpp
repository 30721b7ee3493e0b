#pragma once
// What the loop's end-to-end tests share: the image distance and the Fig 9 timing on a small
// matrix.
#include <cmath>

#include "pmc/recon/image.hpp"
#include "pmc/seqsim/protocol.hpp"

namespace pmc::loop_test {

inline double nrmse(const recon::Image3& a, const recon::Image3& ref) {
  double num = 0, den = 0;
  for (std::size_t i = 0; i < a.data.size(); ++i) {
    const double d = double(a.data[i]) - double(ref.data[i]);
    num += d * d;
    den += double(ref.data[i]) * double(ref.data[i]);
  }
  return std::sqrt(num / den);
}

// 7296 lines of TR 7.5 ms (54.7 s, the fig9 timing) on a coarse matrix, so the loop sees the
// paper's time scales while the test stays small.
inline seqsim::Protocol fig9_timing_protocol() {
  seqsim::Protocol p = seqsim::preset_protocol("quick");
  p.name = "fig9-timing";
  p.matrix = {64, 114, 64};
  p.voxel_mm = Eigen::Vector3d(2.5, 1.4, 2.0);
  p.validate("test");
  return p;
}

}  // namespace pmc::loop_test
