// Trajectory interpolation and the motion CSV format.
#include "pmc/phantoms/motion.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "pmc/core/error.hpp"

namespace pmc::phantoms {
namespace {

constexpr const char* kHeader = "t_s,qw,qx,qy,qz,dx_mm,dy_mm,dz_mm";
constexpr const char* kColumns[8] = {"t_s", "qw", "qx", "qy", "qz", "dx_mm", "dy_mm", "dz_mm"};

// Shortest-path slerp: q and −q are the same rotation, so flip one when their dot is negative.
Eigen::Quaterniond slerp_shortest(const Eigen::Quaterniond& a, Eigen::Quaterniond b, double s) {
  double d = a.dot(b);
  if (d < 0) {
    b.coeffs() = -b.coeffs();
    d = -d;
  }
  if (d > 1.0 - 1e-12) {  // nearly equal: linear blend is exact to rounding and avoids 0/0
    Eigen::Quaterniond q(a.coeffs() * (1 - s) + b.coeffs() * s);
    return q.normalized();
  }
  const double theta = std::acos(std::min(1.0, d));
  const double sa = std::sin((1 - s) * theta) / std::sin(theta),
               sb = std::sin(s * theta) / std::sin(theta);
  Eigen::Quaterniond q(a.coeffs() * sa + b.coeffs() * sb);
  return q.normalized();
}

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r");
  return s.substr(b, e - b + 1);
}

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::string cur;
  std::istringstream in(s);
  while (std::getline(in, cur, sep)) out.push_back(trim(cur));
  if (!s.empty() && s.back() == sep) out.push_back("");
  return out;
}

double parse_number(const std::string& text, const std::string& where, const std::string& column) {
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || end != text.c_str() + text.size())
    throw bad_input(where + ": column " + column + " value '" + text + "' is not a number");
  if (!std::isfinite(v))
    throw bad_input(where + ": column " + column + " value '" + text + "' is not finite");
  return v;
}

Eigen::Vector3d parse_centre(const std::string& line, const std::string& where) {
  const std::string body = trim(line.substr(line.find("centre_mm=") + 10));
  const auto parts = split(body, ',');
  if (parts.size() != 3)
    throw bad_input(where + ": '# centre_mm=' needs 3 comma-separated values, got '" + body + "'");
  return {parse_number(parts[0], where, "centre_x_mm"),
          parse_number(parts[1], where, "centre_y_mm"),
          parse_number(parts[2], where, "centre_z_mm")};
}

PoseSample parse_row(const std::string& line, const std::string& where) {
  const auto f = split(line, ',');
  if (f.size() != 8)
    throw bad_input(where + ": expected 8 columns (" + kHeader + "), got " +
                    std::to_string(f.size()));
  double v[8];
  for (int c = 0; c < 8; ++c) v[c] = parse_number(f[std::size_t(c)], where, kColumns[c]);
  Eigen::Quaterniond q(v[1], v[2], v[3], v[4]);  // Eigen's constructor takes (w, x, y, z)
  const double norm = q.norm();
  if (std::abs(norm - 1.0) > 1e-3) {
    std::ostringstream msg;
    msg << where << ": quaternion (qw,qx,qy,qz)=(" << f[1] << "," << f[2] << "," << f[3] << ","
        << f[4] << ") has norm " << norm << ", expected 1 within 1e-3";
    throw bad_input(msg.str());
  }
  PoseSample s;
  s.t_s = v[0];
  s.pose.q_scanner_from_object = q.normalized();
  s.pose.d_mm = {v[5], v[6], v[7]};
  return s;
}

}  // namespace

Trajectory::Trajectory(std::vector<PoseSample> samples, Eigen::Vector3d centre_mm)
    : samples_(std::move(samples)), centre_mm_(std::move(centre_mm)) {
  for (std::size_t i = 0; i < samples_.size(); ++i) {
    auto& s = samples_[i];
    if (!std::isfinite(s.t_s) || (i > 0 && !(s.t_s > samples_[i - 1].t_s)))
      throw bad_input("trajectory: sample " + std::to_string(i) + " t_s=" + std::to_string(s.t_s) +
                      " must be finite and greater than the previous sample's");
    const double n = s.pose.q_scanner_from_object.norm();
    if (!std::isfinite(n) || std::abs(n - 1.0) > 1e-3)
      throw bad_input("trajectory: sample " + std::to_string(i) + " quaternion norm " +
                      std::to_string(n) + " must be 1 within 1e-3");
    s.pose.q_scanner_from_object.normalize();
    if (!s.pose.d_mm.allFinite())
      throw bad_input("trajectory: sample " + std::to_string(i) + " d_mm must be finite");
  }
  if (!centre_mm_.allFinite()) throw bad_input("trajectory: centre_mm must be finite");
}

Pose Trajectory::at(double t_s) const {
  if (samples_.empty()) return {};
  if (t_s <= samples_.front().t_s) return samples_.front().pose;
  if (t_s >= samples_.back().t_s) return samples_.back().pose;
  const auto hi = std::upper_bound(samples_.begin(), samples_.end(), t_s,
                                   [](double t, const PoseSample& s) { return t < s.t_s; });
  const auto lo = hi - 1;
  const double s = (t_s - lo->t_s) / (hi->t_s - lo->t_s);
  Pose p;
  p.q_scanner_from_object =
      slerp_shortest(lo->pose.q_scanner_from_object, hi->pose.q_scanner_from_object, s);
  p.d_mm = lo->pose.d_mm + s * (hi->pose.d_mm - lo->pose.d_mm);
  return p;
}

double Trajectory::duration_s() const {
  return samples_.size() < 2 ? 0.0 : samples_.back().t_s - samples_.front().t_s;
}

Eigen::Vector3d Trajectory::to_scanner(const Eigen::Vector3d& x_object_mm, double t_s) const {
  const Pose p = at(t_s);
  return p.q_scanner_from_object * (x_object_mm - centre_mm_) + centre_mm_ + p.d_mm;
}

Trajectory read_motion_csv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw bad_input("motion csv " + path + ": cannot open for reading");
  std::string line;
  int line_no = 0;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  bool header_seen = false;
  std::vector<PoseSample> samples;
  while (std::getline(in, line)) {
    ++line_no;
    const std::string t = trim(line);
    const std::string where = path + ":" + std::to_string(line_no);
    if (t.empty()) continue;
    if (t[0] == '#') {
      if (t.find("centre_mm=") != std::string::npos) {
        if (header_seen || !samples.empty())
          throw bad_input(where + ": '# centre_mm=' must come before the header");
        centre = parse_centre(t, where);
      }
      continue;
    }
    if (!header_seen) {
      if (t != kHeader) throw bad_input(where + ": header '" + t + "' must be '" + kHeader + "'");
      header_seen = true;
      continue;
    }
    PoseSample s = parse_row(t, where);
    if (!samples.empty() && !(s.t_s > samples.back().t_s))
      throw bad_input(where + ": column t_s value " + split(t, ',')[0] +
                      " must be greater than the previous row's " +
                      std::to_string(samples.back().t_s));
    samples.push_back(s);
  }
  if (samples.empty())
    throw bad_input("motion csv " + path + ": no data rows (empty file or header only)");
  return Trajectory(std::move(samples), centre);
}

void write_motion_csv(const Trajectory& traj, const std::string& path) {
  const std::string partial = path + ".partial";
  {
    std::FILE* f = std::fopen(partial.c_str(), "w");
    if (!f)
      throw runtime_failure("motion csv " + path + ": cannot open " + partial + " for writing");
    const auto& c = traj.centre_mm();
    std::fprintf(f, "# centre_mm=%.17g,%.17g,%.17g\n%s\n", c.x(), c.y(), c.z(), kHeader);
    for (const auto& s : traj.samples()) {
      const auto& q = s.pose.q_scanner_from_object;  // written w-first
      std::fprintf(f, "%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n", s.t_s, q.w(), q.x(),
                   q.y(), q.z(), s.pose.d_mm.x(), s.pose.d_mm.y(), s.pose.d_mm.z());
    }
    const bool ok = std::ferror(f) == 0;
    if (std::fclose(f) != 0 || !ok) {
      std::remove(partial.c_str());
      throw runtime_failure("motion csv " + path + ": write to " + partial + " failed");
    }
  }
  std::error_code ec;
  std::filesystem::rename(partial, path, ec);
  if (ec) {
    std::remove(partial.c_str());
    throw runtime_failure("motion csv " + path + ": rename from " + partial +
                          " failed: " + ec.message());
  }
}

}  // namespace pmc::phantoms
