#pragma once
// Where the sequence gets the gradient-frame rotation G it applies at each TR's update
// (k_S = G·P·k_L). The TR loop asks once per TR, in TR order; implementations may keep state
// (the closed-loop tracker source in loop/ does).
#include <Eigen/Geometry>
#include <memory>
#include <optional>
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
  // A 6-DOF source also gives the FOV shift that goes with each rotation (docs/engine.md, "FOV
  // shift"): with the tracked pose x_S = R̂·x_ref + t̂ (about the isocentre) and G = R̂·R̂₀ᵀ,
  // Δ = t̂ − G·t̂₀, in mm, scanner frame. shift_mm() is asked right after rotation() for the same
  // TR; a source that has no translation for that TR holds its last one.
  virtual bool six_dof() const { return false; }
  virtual Eigen::Vector3d shift_mm() const { return Eigen::Vector3d::Zero(); }
};

// Degrees of freedom the sequence corrects: 3 (rotation; the paper's) or 6 (rotation and FOV
// shift; needs a six_dof() source). "3" | "6"; anything else throws pmc::Error naming the flag.
int parse_dof(const std::string& text);

// G = I every TR (no correction: the same motion replayed without updates).
std::unique_ptr<OrientationSource> make_no_correction();
// G = A(t_echo)·A(t₀)ᵀ, t₀ the first line's echo time: a perfect, latency-free tracker; six_dof:
// its shift is Δ = t(t_echo) − G·t(t₀) with t = (I − A)·c + d about the motion's centre c.
std::unique_ptr<OrientationSource> make_truth_correction(const phantoms::Trajectory& truth,
                                                         double t0_s);
// G(t) read from a motion-format CSV (translations ignored), sampled at each line's echo time.
std::unique_ptr<OrientationSource> make_file_correction(const std::string& csv_path);
// "none" | "truth" | FILE.csv.
std::unique_ptr<OrientationSource> make_orientation_source(const std::string& spec,
                                                           const phantoms::Trajectory& truth,
                                                           double t0_s);

}  // namespace pmc::seqsim
