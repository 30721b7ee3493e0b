// The calibration file: "# pmcsim device calibration v1" then key = numbers lines.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "pmc/board/calibration_run.hpp"
#include "pmc/core/error.hpp"

namespace pmc::board {
namespace {

void write_fit(std::ostream& out, const std::string& name, const EllipsoidFit& f,
               const char* unit) {
  out << name << "_transform =";
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) out << ' ' << f.transform(r, c);
  out << "\n"
      << name << "_offset_" << unit << " = " << f.centre(0) << ' ' << f.centre(1) << ' '
      << f.centre(2) << "\n"
      << name << "_residual_rms = " << f.residual_rms << "\n"
      << name << "_samples = " << f.samples << "\n";
}

std::vector<double> numbers(const std::map<std::string, std::vector<double>>& kv,
                            const std::string& key, std::size_t n, const std::string& path) {
  const auto it = kv.find(key);
  if (it == kv.end()) throw bad_input("calibration " + path + ": key '" + key + "' missing");
  if (it->second.size() != n)
    throw bad_input("calibration " + path + ": key '" + key + "' needs " + std::to_string(n) +
                    " numbers, got " + std::to_string(it->second.size()));
  return it->second;
}

EllipsoidFit read_fit(const std::map<std::string, std::vector<double>>& kv, const std::string& name,
                      const char* unit, const std::string& path) {
  EllipsoidFit f;
  const auto t = numbers(kv, name + "_transform", 9, path);
  const auto o = numbers(kv, name + "_offset_" + unit, 3, path);
  for (int i = 0; i < 9; ++i) f.transform(i / 3, i % 3) = t[std::size_t(i)];
  f.centre = Eigen::Vector3d(o[0], o[1], o[2]);
  if (kv.contains(name + "_residual_rms"))
    f.residual_rms = numbers(kv, name + "_residual_rms", 1, path)[0];
  f.shape = f.transform * f.transform;
  return f;
}

}  // namespace

void write_calibration(const DeviceCalibration& cal, const std::string& path) {
  const std::string tmp = path + ".partial";
  {
    std::ofstream out(tmp);
    if (!out)
      throw runtime_failure("calibration " + path + ": cannot open " + tmp + " for writing");
    out.precision(10);
    out << "# pmcsim device calibration v1: x_cal = transform·(x_raw − offset), row-major\n";
    write_fit(out, "accel", cal.accel, "mps2");
    write_fit(out, "mag", cal.mag, "T");
    if (cal.gyro.fitted) {
      out << "gyro_b0_bias_rad_s =";
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) out << ' ' << cal.gyro.k_rad_s(r, c);
      out << "\ngyro_bias_rad_s = " << cal.gyro.b_rad_s.transpose()
          << "\ngyro_residual_rms_dps = " << cal.gyro.residual_rms_dps << "\n";
    }
    if (!out) throw runtime_failure("calibration " + path + ": write failed");
  }
  std::filesystem::rename(tmp, path);
}

DeviceCalibration read_calibration(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw bad_input("calibration " + path + ": cannot open for reading");
  std::map<std::string, std::vector<double>> kv;
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    if (line.empty() || line[0] == '#') continue;
    const auto eq = line.find('=');
    if (eq == std::string::npos)
      throw bad_input("calibration " + path + ":" + std::to_string(n) + ": expected key = values");
    std::string key = line.substr(0, eq);
    key.erase(key.find_last_not_of(" \t") + 1);
    std::istringstream vals(line.substr(eq + 1));
    std::string tok;
    while (vals >> tok) {
      char* end = nullptr;
      const double v = std::strtod(tok.c_str(), &end);
      if (*end != '\0' || !std::isfinite(v))
        throw bad_input("calibration " + path + ":" + std::to_string(n) + ": " + key + " value '" +
                        tok + "' is not a finite number");
      kv[key].push_back(v);
    }
  }
  DeviceCalibration cal{read_fit(kv, "accel", "mps2", path), read_fit(kv, "mag", "T", path), {}};
  if (kv.contains("gyro_b0_bias_rad_s")) {  // optional: a log of a moving tumble cannot give it
    const auto k = numbers(kv, "gyro_b0_bias_rad_s", 9, path);
    for (int i = 0; i < 9; ++i) cal.gyro.k_rad_s(i / 3, i % 3) = k[std::size_t(i)];
    const auto b = numbers(kv, "gyro_bias_rad_s", 3, path);
    cal.gyro.b_rad_s = Eigen::Vector3d(b[0], b[1], b[2]);
    cal.gyro.fitted = true;
  }
  return cal;
}

}  // namespace pmc::board
