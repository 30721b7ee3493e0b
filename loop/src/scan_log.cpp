#include "pmc/loop/scan_log.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <limits>
#include <sstream>

#include "pmc/core/error.hpp"

namespace pmc::loop {

double angle_between_deg(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  const double d = std::min(1.0, std::abs(a.normalized().dot(b.normalized())));
  return 2.0 * std::acos(d) * 180.0 / M_PI;
}

std::vector<ScanLogRow> build_scan_log(const seqsim::ScanPlan& plan,
                                       const std::vector<TrRecord>* records,
                                       const std::string& status_name) {
  std::vector<ScanLogRow> rows;
  if (plan.lines.empty()) return rows;
  const Eigen::Quaterniond a0 = plan.lines.front().pose.q_scanner_from_object;
  auto translation = [&](const phantoms::Pose& pose) {
    return phantoms::translation_about_isocentre(pose, plan.centre_mm);
  };
  const Eigen::Vector3d t0 = translation(plan.lines.front().pose);
  rows.reserve(plan.lines.size());
  for (std::size_t i = 0; i < plan.lines.size(); ++i) {
    const seqsim::LinePlan& l = plan.lines[i];
    ScanLogRow r;
    r.tr = l.tr;
    r.t_echo_s = l.t_echo_s;
    r.ideal = (l.pose.q_scanner_from_object * a0.conjugate()).normalized();
    r.applied = Eigen::Quaterniond(l.G).normalized();
    r.err_deg = angle_between_deg(r.applied, r.ideal);
    r.applied_t_mm = l.fov_shift_mm;
    r.t_err_mm = (l.fov_shift_mm - (translation(l.pose) - r.ideal.toRotationMatrix() * t0)).norm();
    r.status = status_name;
    r.err_deg_unpredicted = r.err_deg;
    if (records && i < records->size()) {
      const TrRecord& rec = (*records)[i];
      r.age_ms = rec.age_ms;
      r.miss = rec.miss;
      r.status = rec.rejected ? "REJECTED" : tracker::estimate_status_name(rec.status);
      r.err_deg_unpredicted = angle_between_deg(rec.g_unpredicted, r.ideal);
    }
    rows.push_back(r);
  }
  return rows;
}

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return kNaN;
  std::sort(v.begin(), v.end());
  const double pos = p * double(v.size() - 1);
  const auto lo = std::size_t(std::floor(pos));
  const auto hi = std::min(v.size() - 1, lo + 1);
  return v[lo] + (pos - double(lo)) * (v[hi] - v[lo]);
}

// Mean squared angle between the applied rotations and the truth delayed by tau.
double delay_cost(const std::vector<ScanLogRow>& rows, const std::vector<std::size_t>& moving,
                  const phantoms::Trajectory& truth, double t0, double tau) {
  const Eigen::Quaterniond a0 = truth.at(t0 - tau).q_scanner_from_object;
  double sum = 0;
  for (auto i : moving) {
    const Eigen::Quaterniond ideal =
        truth.at(rows[i].t_echo_s - tau).q_scanner_from_object * a0.conjugate();
    const double e = angle_between_deg(rows[i].applied, ideal);
    sum += e * e;
  }
  return sum / double(moving.size());
}

// The lines acquired while the object turned faster than 1°/s (a central difference over ±2 ms).
std::vector<std::size_t> moving_lines(const std::vector<ScanLogRow>& rows,
                                      const phantoms::Trajectory& truth) {
  std::vector<std::size_t> moving;
  const double dt = 2e-3;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const double t = rows[i].t_echo_s;
    const double rate = angle_between_deg(truth.at(t + dt).q_scanner_from_object,
                                          truth.at(t - dt).q_scanner_from_object) /
                        (2 * dt);
    if (rate > 1.0) moving.push_back(i);
  }
  return moving;
}

double fit_delay_ms(const std::vector<ScanLogRow>& rows, const phantoms::Trajectory& truth) {
  // Only lines acquired during motion tell a delay.
  const std::vector<std::size_t> moving = moving_lines(rows, truth);
  if (moving.size() < 10) return kNaN;
  const double t0 = rows.front().t_echo_s;
  double best = 0, best_cost = INFINITY;
  for (double tau_ms = -5; tau_ms <= 80; tau_ms += 0.5) {
    const double c = delay_cost(rows, moving, truth, t0, tau_ms * 1e-3);
    if (c < best_cost) best_cost = c, best = tau_ms;
  }
  const double centre = best;
  for (double tau_ms = centre - 0.5; tau_ms <= centre + 0.5; tau_ms += 0.02) {
    const double c = delay_cost(rows, moving, truth, t0, tau_ms * 1e-3);
    if (c < best_cost) best_cost = c, best = tau_ms;
  }
  return best;
}

std::string fmt(double v, int precision) {
  if (!std::isfinite(v)) return "nan";
  std::ostringstream s;
  s << std::fixed << std::setprecision(precision) << v;
  return s.str();
}

// A summary value: "none" where there is no value (no age without an applied estimate, no delay
// fit when the object never moved), so the summary line never prints a NaN.
std::string fmt_summary(double v, int precision) {
  return std::isfinite(v) ? fmt(v, precision) : "none";
}

}  // namespace

ScanLogSummary summarize_scan_log(const std::vector<ScanLogRow>& rows,
                                  const phantoms::Trajectory& truth) {
  ScanLogSummary s;
  s.trs = int(rows.size());
  std::vector<double> ages;
  double sq = 0, sq_t = 0, sq_u = 0;
  for (const auto& r : rows) {
    sq_t += r.t_err_mm * r.t_err_mm;
    sq_u += r.err_deg_unpredicted * r.err_deg_unpredicted;
    s.rejected += r.status == "REJECTED" ? 1 : 0;
    s.misses += r.miss ? 1 : 0;
    if (std::isfinite(r.age_ms)) ages.push_back(r.age_ms);
    sq += r.err_deg * r.err_deg;
    s.err_max_deg = std::max(s.err_max_deg, r.err_deg);
  }
  s.err_rms_deg = rows.empty() ? 0 : std::sqrt(sq / double(rows.size()));
  s.t_err_rms_mm = rows.empty() ? 0 : std::sqrt(sq_t / double(rows.size()));
  s.err_rms_deg_unpredicted = rows.empty() ? 0 : std::sqrt(sq_u / double(rows.size()));
  {
    const std::vector<std::size_t> moving = moving_lines(rows, truth);
    std::vector<bool> is_moving(rows.size(), false);
    for (auto i : moving) is_moving[i] = true;
    double sm = 0, ss = 0;
    for (std::size_t i = 0; i < rows.size(); ++i)
      (is_moving[i] ? sm : ss) += rows[i].err_deg * rows[i].err_deg;
    const std::size_t n_static = rows.size() - moving.size();
    s.err_rms_deg_moving = moving.empty() ? kNaN : std::sqrt(sm / double(moving.size()));
    s.err_rms_deg_static = n_static == 0 ? kNaN : std::sqrt(ss / double(n_static));
  }
  s.age_p50_ms = percentile(ages, 0.5);
  s.age_p999_ms = percentile(ages, 0.999);
  s.age_max_ms = ages.empty() ? kNaN : *std::max_element(ages.begin(), ages.end());
  s.delay_fit_ms = rows.empty() ? kNaN : fit_delay_ms(rows, truth);
  return s;
}

std::string ScanLogSummary::line() const {
  return "trs=" + std::to_string(trs) + " misses=" + std::to_string(misses) +
         " age_p50_ms=" + fmt_summary(age_p50_ms, 3) +
         " age_p999_ms=" + fmt_summary(age_p999_ms, 3) +
         " age_max_ms=" + fmt_summary(age_max_ms, 3) +
         " err_rms_deg=" + fmt_summary(err_rms_deg, 4) +
         " err_max_deg=" + fmt_summary(err_max_deg, 4) +
         " delay_fit_ms=" + fmt_summary(delay_fit_ms, 2) +
         " t_err_rms_mm=" + fmt_summary(t_err_rms_mm, 4) +
         " err_rms_deg_unpredicted=" + fmt_summary(err_rms_deg_unpredicted, 4) +
         " err_rms_deg_moving=" + fmt_summary(err_rms_deg_moving, 4) +
         " err_rms_deg_static=" + fmt_summary(err_rms_deg_static, 4) +
         " rejected=" + std::to_string(rejected);
}

void write_scan_log(const std::string& path, const std::vector<ScanLogRow>& rows,
                    const ScanLogSummary& summary, bool complete) {
  const std::string tmp = path + ".partial";
  {
    std::ofstream f(tmp);
    if (!f) throw runtime_failure("scan log: cannot write " + tmp);
    f << "tr,t_echo_s,ideal_qw,ideal_qx,ideal_qy,ideal_qz,applied_qw,applied_qx,applied_qy,applied_"
         "qz,age_ms,"
         "err_deg,status,miss,applied_t_mm_x,applied_t_mm_y,applied_t_mm_z,t_err_mm,"
         "err_deg_unpredicted\n";
    f << std::setprecision(9);
    for (const auto& r : rows) {
      f << r.tr << ',' << r.t_echo_s << ',' << r.ideal.w() << ',' << r.ideal.x() << ','
        << r.ideal.y() << ',' << r.ideal.z() << ',' << r.applied.w() << ',' << r.applied.x() << ','
        << r.applied.y() << ',' << r.applied.z() << ',' << fmt(r.age_ms, 4) << ',' << r.err_deg
        << ',' << r.status << ',' << (r.miss ? 1 : 0) << ',' << r.applied_t_mm.x() << ','
        << r.applied_t_mm.y() << ',' << r.applied_t_mm.z() << ',' << r.t_err_mm << ','
        << r.err_deg_unpredicted << '\n';
    }
    if (!complete) f << "# incomplete: interrupted after " << rows.size() << " TRs\n";
    f << "# " << summary.line() << '\n';
    f.flush();
    if (!f) {
      std::remove(tmp.c_str());
      throw runtime_failure("scan log: write failed for " + tmp + " (disk full?)");
    }
  }
  if (!complete) return;
  if (std::rename(tmp.c_str(), path.c_str()) != 0)
    throw runtime_failure("scan log: cannot rename " + tmp);
}

}  // namespace pmc::loop
