// libFuzzer target: pmc::phantoms::read_motion_csv on arbitrary bytes. A file it accepts must
// give a trajectory the rest of the code can trust (finite, unit quaternions, increasing time).
#include <cmath>
#include <cstdlib>

#include "fuzz_util.hpp"
#include "pmc/phantoms/motion.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return pmc::fuzz::run_reader(data, size, ".csv", [](const std::string& path) {
    const pmc::phantoms::Trajectory traj = pmc::phantoms::read_motion_csv(path);
    const auto& s = traj.samples();
    for (std::size_t i = 0; i < s.size(); ++i) {
      if (!std::isfinite(s[i].t_s) || (i > 0 && !(s[i].t_s > s[i - 1].t_s))) std::abort();
      if (std::abs(s[i].pose.q_scanner_from_object.norm() - 1.0) > 1e-9) std::abort();
      if (!s[i].pose.d_mm.allFinite()) std::abort();
    }
    if (!traj.centre_mm().allFinite()) std::abort();
    if (!s.empty()) {  // interpolation between accepted rows must stay a rotation
      const double t = 0.5 * (s.front().t_s + s.back().t_s);
      if (std::abs(traj.at(t).q_scanner_from_object.norm() - 1.0) > 1e-9) std::abort();
    }
  });
}
