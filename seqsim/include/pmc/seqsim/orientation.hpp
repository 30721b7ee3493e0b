#pragma once
// Where the sequence gets the gradient-frame rotation G it applies at each TR's update
// (k_S = G·P·k_L). The TR loop asks once per TR, in TR order; implementations may keep state
// (the closed-loop tracker source in loop/ does).
#include <Eigen/Geometry>
#include <memory>
#include <string>

#include "pmc/phantoms/motion.hpp"

namespace pmc::seqsim {

struct TrTiming {
  int tr = 0;
  double t_update_s = 0;  // the TR's start (its excitation): when the gradients are updated
  double t_echo_s = 0;    // the TR's echo time
};

class OrientationSource {
 public:
  virtual ~OrientationSource() = default;
  // G as a unit quaternion (w-first in spirit: Eigen stores xyzw), scanner frame.
  virtual Eigen::Quaterniond rotation(const TrTiming& timing) = 0;
  virtual std::string name() const = 0;
};

// G = I every TR (no correction: the same motion replayed without updates).
std::unique_ptr<OrientationSource> make_no_correction();
// G = A(t_echo)·A(t₀)ᵀ, t₀ the first line's echo time: a perfect, latency-free tracker.
std::unique_ptr<OrientationSource> make_truth_correction(const phantoms::Trajectory& truth,
                                                         double t0_s);
// G(t) read from a motion-format CSV (translations ignored), sampled at each line's echo time.
std::unique_ptr<OrientationSource> make_file_correction(const std::string& csv_path);
// "none" | "truth" | FILE.csv.
std::unique_ptr<OrientationSource> make_orientation_source(const std::string& spec,
                                                           const phantoms::Trajectory& truth,
                                                           double t0_s);

}  // namespace pmc::seqsim
