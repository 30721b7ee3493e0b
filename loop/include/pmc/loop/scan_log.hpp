#pragma once
// Per-TR scan log (docs/realtime.md): ideal = A(t_echo)·A(t₀)ᵀ, applied = G, age = sensor sample
// → gradient update, err = ∠(applied, ideal); the FOV shift applied and its error against the ideal
// Δ = t(t_echo) − I·t(t₀) (t = (I − A)·c + d, I the ideal rotation); the summary line closes both
// stdout and the file.
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "pmc/loop/virtual_tracker.hpp"
#include "pmc/phantoms/motion.hpp"
#include "pmc/seqsim/scan_plan.hpp"

namespace pmc::loop {

struct ScanLogRow {
  int tr = 0;
  double t_echo_s = 0;
  Eigen::Quaterniond ideal = Eigen::Quaterniond::Identity();
  Eigen::Quaterniond applied = Eigen::Quaterniond::Identity();
  double age_ms = 0;
  double err_deg = 0;
  std::string status;  // OK | STALE | NO_DATA | REJECTED (tracker), TRUTH, NONE, FILE
  bool miss = false;
  Eigen::Vector3d applied_t_mm = Eigen::Vector3d::Zero();  // the line's FOV shift (0 at dof 3)
  double t_err_mm = 0;                                     // |applied − ideal shift|
  double err_deg_unpredicted = 0;  // err_deg of the G the source had without its prediction
};

struct ScanLogSummary {
  int trs = 0;
  int misses = 0;
  double age_p50_ms = 0, age_p999_ms = 0, age_max_ms = 0;
  double err_rms_deg = 0, err_max_deg = 0;
  double delay_fit_ms = 0;  // NaN when the object never moved
  double t_err_rms_mm = 0;
  double err_rms_deg_unpredicted = 0;
  // err_rms over the lines acquired while the object turned faster than 1°/s, and the others (NaN
  // when there are none).
  double err_rms_deg_moving = 0, err_rms_deg_static = 0;
  int rejected = 0;  // replies the rejection gate held back
  // "trs=N misses=M age_p50_ms=… …"; a value that does not exist (NaN above) reads "none".
  std::string line() const;
};

// records: the tracker source's per-TR records (nullptr for none/truth/file: status_name is used).
std::vector<ScanLogRow> build_scan_log(const seqsim::ScanPlan& plan,
                                       const std::vector<TrRecord>* records,
                                       const std::string& status_name);
ScanLogSummary summarize_scan_log(const std::vector<ScanLogRow>& rows,
                                  const phantoms::Trajectory& truth);
// Written via PATH.partial and renamed; the last line is "# " + summary.line(). complete = false
// (an interrupted scan): the file stays PATH.partial, with "# incomplete" before the summary.
void write_scan_log(const std::string& path, const std::vector<ScanLogRow>& rows,
                    const ScanLogSummary& summary, bool complete = true);
double angle_between_deg(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b);

}  // namespace pmc::loop
