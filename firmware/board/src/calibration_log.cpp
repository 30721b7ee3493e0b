#include "pmc/board/calibration_log.hpp"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

#include "pmc/board/virtual_board.hpp"
#include "pmc/core/error.hpp"

namespace pmc::board {
namespace {

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> f;
  std::stringstream ss(line);
  for (std::string c; std::getline(ss, c, ',');) f.push_back(c);
  return f;
}

double number(const std::string& text, const std::string& where) {
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || *end != '\0' || !std::isfinite(v))
    throw bad_input(where + " value '" + text + "' is not a finite number");
  return v;
}

// The script ships in the source tree: look upwards from the executable, or at $PMC_SCRIPTS_DIR.
std::string find_script() {
  if (const char* dir = std::getenv("PMC_SCRIPTS_DIR"))
    return std::string(dir) + "/plot_calibration.py";
  std::error_code ec;
  std::filesystem::path p = std::filesystem::read_symlink("/proc/self/exe", ec).parent_path();
  for (int up = 0; up < 5 && !p.empty(); ++up, p = p.parent_path())
    if (std::filesystem::exists(p / "scripts/plot_calibration.py"))
      return (p / "scripts/plot_calibration.py").string();
  throw runtime_failure(
      "calibrate --plot: scripts/plot_calibration.py not found (set PMC_SCRIPTS_DIR)");
}

}  // namespace

RawVectors read_raw_log(const std::string& path, double skip_before_s) {
  std::ifstream in(path);
  if (!in) throw bad_input("calibrate: cannot open log " + path);
  std::string line;
  std::getline(in, line);
  const auto header = split(line);
  const char* names[7] = {"t_s", "raw_ax", "raw_ay", "raw_az", "raw_mx", "raw_my", "raw_mz"};
  std::size_t col[7];
  for (int i = 0; i < 7; ++i) {
    std::size_t c = 0;
    while (c < header.size() && header[c] != names[i]) ++c;
    if (c == header.size())
      throw bad_input("calibrate: log " + path + " has no column " + names[i]);
    col[i] = c;
  }
  const firmware::SensorScales sc = board_scales();
  RawVectors raw;
  for (int n = 2; std::getline(in, line); ++n) {
    if (line.empty() || line[0] == '#') continue;
    const auto f = split(line);
    const std::string where = path + ":" + std::to_string(n);
    if (f.size() < header.size())
      throw bad_input(where + ": expected " + std::to_string(header.size()) + " columns");
    if (number(f[col[0]], where + " t_s") < skip_before_s) continue;
    Eigen::Vector3d a, m;
    for (int j = 0; j < 3; ++j) {
      a(j) = number(f[col[1 + j]], where + " " + names[1 + j]) * double(sc.accel_mps2_per_count);
      m(j) = number(f[col[4 + j]], where + " " + names[4 + j]) * double(sc.mag_tesla_per_count);
    }
    raw.accel_mps2.push_back(a);
    raw.mag_T.push_back(m);
  }
  return raw;
}

void plot_calibration(const RawVectors& raw, const DeviceCalibration& cal,
                      const std::string& png_path) {
  const std::string points = png_path + ".points.csv";
  {
    std::ofstream out(points);
    if (!out) throw runtime_failure("calibrate --plot: cannot write " + points);
    out << "sensor,raw_x,raw_y,raw_z,cal_x,cal_y,cal_z\n";
    auto emit = [&](const char* name, const std::vector<Eigen::Vector3d>& v,
                    const EllipsoidFit& fit) {
      const double radius =
          1.0 / std::cbrt(fit.transform.determinant());  // mean radius of the ellipsoid
      for (std::size_t i = 0; i < v.size(); i += std::max<std::size_t>(1, v.size() / 1500)) {
        const Eigen::Vector3d r = v[i] / radius, c = fit.transform * (v[i] - fit.centre);
        out << name << ',' << r(0) << ',' << r(1) << ',' << r(2) << ',' << c(0) << ',' << c(1)
            << ',' << c(2) << '\n';
      }
    };
    emit("accelerometer", raw.accel_mps2, cal.accel);
    emit("magnetometer", raw.mag_T, cal.mag);
  }
  const std::string cmd =
      "/usr/bin/python3 '" + find_script() + "' '" + points + "' '" + png_path + "'";
  if (std::system(cmd.c_str()) != 0)
    throw runtime_failure("calibrate --plot: plotting failed: " + cmd);
}

}  // namespace pmc::board
