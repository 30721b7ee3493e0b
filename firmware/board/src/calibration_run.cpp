// GCC 12 reports false -Wmaybe-uninitialized inside Eigen's AVX-512 GEMM kernels instantiated here.
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include "pmc/board/calibration_run.hpp"

#include <Eigen/Dense>
#include <cmath>

#include "pmc/board/virtual_board.hpp"

namespace pmc::board {
namespace {

// Orientation k of n: B0 direction on a Fibonacci spiral in the device frame, roll by golden angle.
Eigen::Quaterniond pose(int k, int n) {
  const double golden = 3.14159265358979323846 * (3.0 - std::sqrt(5.0));
  const double z = 1.0 - 2.0 * (k + 0.5) / n, r = std::sqrt(1.0 - z * z);
  const Eigen::Vector3d b0_device(r * std::cos(golden * k), r * std::sin(golden * k), z);
  const Eigen::Quaterniond tilt =
      Eigen::Quaterniond::FromTwoVectors(b0_device, Eigen::Vector3d::UnitZ());
  return Eigen::Quaterniond(Eigen::AngleAxisd(golden * k * 1.7, Eigen::Vector3d::UnitZ())) * tilt;
}

}  // namespace

firmware::SensorCalibration to_firmware(const EllipsoidFit& fit) {
  firmware::SensorCalibration c{};
  for (int r = 0; r < 3; ++r)
    c.transform.row[r] = {float(fit.transform(r, 0)), float(fit.transform(r, 1)),
                          float(fit.transform(r, 2))};
  c.offset = {float(fit.centre(0)), float(fit.centre(1)), float(fit.centre(2))};
  return c;
}

RawVectors calibration_samples(const BoardConfig& config, const phantoms::ScannerGeometry& scanner,
                               int orientations, int samples_per_pose) {
  BoardConfig c = config;
  c.mech.vibration = false;  // the calibration run is not during a scan
  c.mag.gradient_field = false;
  c.seed = config.seed + 0x5EED;  // its own noise realisation
  VirtualBoard board(c);
  const firmware::SensorScales sc = board_scales();
  const Eigen::Vector3d g = scanner.gravity_direction().normalized() * scanner.gravity_mps2;
  RawVectors out;
  for (int k = 0; k < orientations; ++k) {
    WorldState w;
    w.q_scanner_from_device = pose(k, orientations);
    w.omega_device_rad_s.setZero();
    w.specific_force_scanner_mps2 = -g;
    w.b0_scanner = scanner.b0_direction().normalized();
    w.b_magnitude_T = scanner.b0_tesla;
    for (int i = 0; i < samples_per_pose; ++i) {
      const BoardSample s = board.sample([&](double) { return w; }, 0.0, 1.0 / c.sample_rate_hz);
      Eigen::Vector3d a = s.accel_mps2, m = s.mag_T;
      for (int j = 0; j < 3; ++j) {  // the firmware sees counts when the sensors quantise
        if (c.accel.quantisation) a(j) = s.counts.raw[j] * double(sc.accel_mps2_per_count);
        if (c.mag.quantisation) m(j) = s.counts.raw[6 + j] * double(sc.mag_tesla_per_count);
      }
      Eigen::Vector3d rate = s.gyro_rad_s;
      for (int j = 0; j < 3; ++j)
        if (c.gyro.quantisation) rate(j) = s.counts.raw[3 + j] * double(sc.gyro_rad_s_per_count);
      out.gyro_rad_s.push_back(rate);
      out.accel_mps2.push_back(a);
      out.mag_T.push_back(m);
    }
  }
  return out;
}

firmware::Mat3 to_firmware(const Eigen::Matrix3d& m) {
  firmware::Mat3 r{};
  for (int i = 0; i < 3; ++i) r.row[i] = {float(m(i, 0)), float(m(i, 1)), float(m(i, 2))};
  return r;
}

namespace {

GyroBiasFit fit_gyro_bias(const std::vector<Eigen::Vector3d>& gyro,
                          const std::vector<Eigen::Vector3d>& mag, const EllipsoidFit& mag_fit) {
  GyroBiasFit f;
  if (gyro.size() != mag.size() || gyro.size() < 12) return f;
  // Per axis: g_j = b_j + k_j·u, four unknowns, the same design matrix for all three axes.
  Eigen::MatrixXd a(gyro.size(), 4);
  Eigen::MatrixXd y(gyro.size(), 3);
  for (std::size_t i = 0; i < gyro.size(); ++i) {
    const Eigen::Vector3d u = (mag_fit.transform * (mag[i] - mag_fit.centre)).normalized();
    a.row(Eigen::Index(i)) << 1.0, u.transpose();
    y.row(Eigen::Index(i)) = gyro[i].transpose();
  }
  const Eigen::MatrixXd x = a.colPivHouseholderQr().solve(y);  // 4 x 3
  f.fitted = true;
  f.b_rad_s = x.row(0).transpose();
  f.k_rad_s = x.bottomRows(3).transpose();
  f.residual_rms_dps =
      std::sqrt((a * x - y).squaredNorm() / double(y.size())) * 180.0 / 3.14159265358979323846;
  return f;
}

}  // namespace

DeviceCalibration fit_calibration(const RawVectors& raw) {
  DeviceCalibration c{fit_ellipsoid(raw.accel_mps2, "accelerometer calibration"),
                      fit_ellipsoid(raw.mag_T, "magnetometer calibration"),
                      {}};
  c.gyro = fit_gyro_bias(raw.gyro_rad_s, raw.mag_T, c.mag);
  return c;
}

phantoms::Trajectory calibration_tumble(double duration_s) {
  std::vector<phantoms::PoseSample> samples;
  const double kDeg = 3.14159265358979323846 / 180.0;
  for (double t = 0; t <= duration_s + 1e-9; t += 0.01) {
    const Eigen::Quaterniond q = Eigen::AngleAxisd(23 * kDeg * t, Eigen::Vector3d::UnitY()) *
                                 Eigen::AngleAxisd(11 * kDeg * t, Eigen::Vector3d::UnitX()) *
                                 Eigen::AngleAxisd(7.3 * kDeg * t, Eigen::Vector3d::UnitZ());
    samples.push_back({t, {q, Eigen::Vector3d::Zero()}});
  }
  return phantoms::Trajectory(std::move(samples));
}

DeviceCalibration run_calibration(const BoardConfig& config,
                                  const phantoms::ScannerGeometry& scanner) {
  return fit_calibration(calibration_samples(config, scanner));
}

}  // namespace pmc::board
