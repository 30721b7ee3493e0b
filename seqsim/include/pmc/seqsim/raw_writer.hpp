#pragma once
// ISMRMRD HDF5 raw data in the layout of docs/CONVENTIONS.md: header XML (encoding, matrix, FOV,
// TR/TE/flip, channels), one acquisition per line with its time stamp, counters, read/phase/slice
// directions as rotated by G (LPS), the FOV position rotated by G (LPS mm) and user_float[0] = echo
// time in scan seconds. Written as PATH.partial and renamed when complete.
#include <optional>
#include <string>

#include "pmc/seqsim/engine.hpp"
#include "pmc/seqsim/scan_plan.hpp"

namespace pmc::seqsim {

struct RawInfo {
  std::string phantom = "pineapple", motion = "stationary", correction = "none", effects = "none";
  std::uint64_t seed = 1;
  double snr = 0;
  Eigen::Vector3d fov_centre_mm = Eigen::Vector3d::Zero();  // scanner frame, at the reference
  // The receiver noise's own seed when it is not `seed` (userParameterLong noise_seed; absent
  // otherwise, so files without one are unchanged).
  std::optional<std::uint64_t> noise_seed = {};
  // Degrees of freedom corrected (userParameterLong dof when 6; each line's position then carries
  // its FOV shift).
  int dof = 3;
};

// Throws pmc::Error (bad input) if PATH.partial cannot be created next to PATH.
void check_writable(const std::string& path);
void write_ismrmrd(const std::string& path, const ScanPlan& plan, const KSpace& ks,
                   const RawInfo& info);
// An interrupted scan: the plan's lines (the first plan.lines.size() of ks, in TR order) into
// PATH.partial, which is kept (never renamed) and whose header carries the userParameterString
// incomplete = "interrupted: N of M lines" (M = lines_planned). Returns PATH.partial.
std::string write_ismrmrd_incomplete(const std::string& path, const ScanPlan& plan,
                                     const KSpace& ks, const RawInfo& info, int lines_planned);

inline Eigen::Vector3d lps_from_scanner(const Eigen::Vector3d& v) {
  return {-v.x(), -v.y(), v.z()};
}

}  // namespace pmc::seqsim
