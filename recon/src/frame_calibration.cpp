#include "pmc/recon/frame_calibration.hpp"

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>

#include "pmc/core/error.hpp"

namespace pmc::recon {
namespace {

constexpr double kDeg = 180.0 / M_PI;
constexpr double kUnitTolerance = 1e-3;

std::string num(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

std::string trim(std::string s) {
  while (!s.empty() && (s.back() == '\r' || s.back() == ' ' || s.back() == '\t')) s.pop_back();
  std::size_t b = 0;
  while (b < s.size() && (s[b] == ' ' || s[b] == '\t')) ++b;
  return s.substr(b);
}

std::vector<std::string> split(const std::string& line, char sep) {
  std::vector<std::string> out;
  std::string cell;
  std::istringstream in(line);
  while (std::getline(in, cell, sep)) out.push_back(trim(cell));
  if (!line.empty() && line.back() == sep) out.emplace_back();
  return out;
}

// A finite number, the whole text; `where` names file, row and field for the error.
double parse_number(const std::string& text, const std::string& where) {
  const char* begin = text.c_str();
  char* end = nullptr;
  const double v = std::strtod(begin, &end);
  if (text.empty() || end != begin + text.size() || !std::isfinite(v))
    throw bad_input(where + "='" + text + "' is not a finite number");
  return v;
}

// w-first components -> a unit quaternion (normalised), refusing a norm off 1 by > 1e-3.
Eigen::Quaterniond unit_quaternion(const double wxyz[4], const std::string& where) {
  const double n =
      std::sqrt(wxyz[0] * wxyz[0] + wxyz[1] * wxyz[1] + wxyz[2] * wxyz[2] + wxyz[3] * wxyz[3]);
  if (!(std::abs(n - 1.0) <= kUnitTolerance))
    throw bad_input(where + " has norm " + num(n) +
                    ", expected a unit quaternion (|norm - 1| <= " + num(kUnitTolerance) + ")");
  return Eigen::Quaterniond(wxyz[0] / n, wxyz[1] / n, wxyz[2] / n, wxyz[3] / n);
}

void write_atomic(const std::string& path, const std::string& text, const char* what) {
  const std::string tmp = path + ".partial";
  {
    std::ofstream out(tmp);
    if (!out) throw runtime_failure(std::string(what) + " " + path + ": cannot open " + tmp);
    out << text;
    out.flush();
    if (!out) throw runtime_failure(std::string(what) + " " + path + ": write failed");
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec)
    throw runtime_failure(std::string(what) + " " + path + ": rename failed: " + ec.message());
}

std::string wxyz_text(const Eigen::Quaterniond& q, const char* sep) {
  char buf[160];
  std::snprintf(buf, sizeof buf, "%.12f%s%.12f%s%.12f%s%.12f", q.w(), sep, q.x(), sep, q.y(), sep,
                q.z());
  return buf;
}

}  // namespace

Eigen::Vector3d rotation_vector(const Eigen::Quaterniond& q_in) {
  Eigen::Quaterniond q = q_in.normalized();
  if (q.w() < 0) q.coeffs() *= -1;
  const Eigen::Vector3d v = q.vec();
  const double s = v.norm();
  if (s < 1e-300) return Eigen::Vector3d::Zero();
  return v * (2.0 * std::atan2(s, q.w()) / s);
}

double frame_residual_deg(const Eigen::Quaterniond& x, const RotationPair& p) {
  const Eigen::Quaterniond predicted = x * p.sensor * x.conjugate();
  return rotation_vector(p.reg * predicted.conjugate()).norm() * kDeg;
}

FrameFit fit_frame(const std::vector<RotationPair>& pairs) {
  if (pairs.size() < 2)
    throw bad_input("frame fit: " + std::to_string(pairs.size()) +
                    " pair(s); need at least two with non-parallel axes");
  std::vector<Eigen::Vector3d> alpha, beta;
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    alpha.push_back(rotation_vector(pairs[i].sensor));
    beta.push_back(rotation_vector(pairs[i].reg));
    const double a = alpha.back().norm() * kDeg, b = beta.back().norm() * kDeg;
    if (!(std::min(a, b) >= kFrameMinPairAngleDeg))
      throw bad_input("frame fit: pair " + std::to_string(i + 1) + " rotates " + num(a) +
                      " deg (sensor) / " + num(b) + " deg (registration); each must be >= " +
                      num(kFrameMinPairAngleDeg) + " deg for its axis to be defined");
  }
  FrameFit fit;
  for (std::size_t i = 0; i < alpha.size(); ++i)
    for (std::size_t j = i + 1; j < alpha.size(); ++j) {
      const double c = std::abs(alpha[i].normalized().dot(alpha[j].normalized()));
      fit.axis_spread_deg = std::max(fit.axis_spread_deg, std::acos(std::min(1.0, c)) * kDeg);
    }
  if (!(fit.axis_spread_deg >= kFrameMinAxisSpreadDeg))
    throw bad_input("frame fit: the sensor axes of the " + std::to_string(pairs.size()) +
                    " pairs are within " + num(fit.axis_spread_deg) +
                    " deg of parallel; need two pairs whose axes differ by >= " +
                    num(kFrameMinAxisSpreadDeg) + " deg (one axis leaves X free about it)");
  // max over X of Σ β_iᵀ·X·α_i = tr(Xᵀ·M), M = Σ β_i·α_iᵀ = U·S·Vᵀ: X = U·diag(1, 1, det(U·Vᵀ))·Vᵀ.
  Eigen::Matrix3d m = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < alpha.size(); ++i) m += beta[i] * alpha[i].transpose();
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  d(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1.0 : 1.0;
  const Eigen::Matrix3d x = svd.matrixU() * d * svd.matrixV().transpose();
  fit.x = Eigen::Quaterniond(x).normalized();
  if (fit.x.w() < 0) fit.x.coeffs() *= -1;
  double ss = 0;
  for (const auto& p : pairs) {
    fit.residual_deg.push_back(frame_residual_deg(fit.x, p));
    ss += fit.residual_deg.back() * fit.residual_deg.back();
    fit.max_deg = std::max(fit.max_deg, fit.residual_deg.back());
  }
  fit.rms_deg = std::sqrt(ss / double(pairs.size()));
  return fit;
}

std::vector<RotationPair> read_pairs(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw bad_input("pairs " + path + ": cannot open for reading");
  std::string line;
  if (!std::getline(in, line))
    throw bad_input("pairs " + path + ": empty, expected the header " + kPairsHeader);
  if (trim(line) != kPairsHeader)
    throw bad_input("pairs " + path + ": header '" + trim(line) + "', expected " + kPairsHeader);
  const std::vector<std::string> names = split(kPairsHeader, ',');
  std::vector<RotationPair> out;
  for (int row = 1; std::getline(in, line); ++row) {
    if (trim(line).empty()) continue;
    const std::vector<std::string> f = split(line, ',');
    const std::string at = "pairs " + path + ": row " + std::to_string(row);
    if (f.size() != names.size())
      throw bad_input(at + " has " + std::to_string(f.size()) + " fields, expected " +
                      std::to_string(names.size()));
    double v[8];
    for (std::size_t k = 0; k < 8; ++k) v[k] = parse_number(f[k], at + " field " + names[k]);
    RotationPair p;
    p.sensor = unit_quaternion(v, at + " sensor quaternion");
    p.reg = unit_quaternion(v + 4, at + " reg quaternion");
    out.push_back(p);
  }
  if (out.empty()) throw bad_input("pairs " + path + ": no rows after the header, expected pairs");
  return out;
}

void write_pairs(const std::string& path, const std::vector<RotationPair>& pairs) {
  std::string text = std::string(kPairsHeader) + "\n";
  for (const auto& p : pairs) text += wxyz_text(p.sensor, ",") + "," + wxyz_text(p.reg, ",") + "\n";
  write_atomic(path, text, "pairs");
}

Eigen::Quaterniond read_frame(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw bad_input("frame " + path + ": cannot open for reading");
  std::string line;
  std::optional<Eigen::Quaterniond> x;
  for (int n = 1; std::getline(in, line); ++n) {
    const std::string t = trim(line);
    if (t.empty() || t[0] == '#') continue;
    const std::string at = "frame " + path + ":" + std::to_string(n);
    if (x) throw bad_input(at + ": a second data line, expected one line 'qw qx qy qz'");
    std::istringstream words(t);
    std::vector<std::string> w;
    for (std::string s; words >> s;) w.push_back(s);
    if (w.size() != 4)
      throw bad_input(at + ": " + std::to_string(w.size()) + " values, expected 4: qw qx qy qz");
    const char* const names[4] = {"qw", "qx", "qy", "qz"};
    double v[4];
    for (int k = 0; k < 4; ++k) v[k] = parse_number(w[std::size_t(k)], at + ": " + names[k]);
    x = unit_quaternion(v, at + ": X");
  }
  if (!x) throw bad_input("frame " + path + ": no data line, expected one line 'qw qx qy qz'");
  return *x;
}

void write_frame(const std::string& path, const FrameFit& fit) {
  std::string text =
      "# X, the rotation from the tracker's reference frame to the gradient frame: A_reg = "
      "X*B_sensor*X^T\n# qw qx qy qz (Hamilton, w first)\n";
  char buf[160];
  std::snprintf(buf, sizeof buf, "# pairs=%zu residual_rms_deg=%.4f residual_max_deg=%.4f\n",
                fit.residual_deg.size(), fit.rms_deg, fit.max_deg);
  text += buf;
  for (std::size_t i = 0; i < fit.residual_deg.size(); ++i) {
    std::snprintf(buf, sizeof buf, "# pair %zu residual_deg=%.4f\n", i + 1, fit.residual_deg[i]);
    text += buf;
  }
  text += wxyz_text(fit.x, " ") + "\n";
  write_atomic(path, text, "frame");
}

}  // namespace pmc::recon
