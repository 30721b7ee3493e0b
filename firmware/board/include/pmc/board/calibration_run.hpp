#pragma once
// The calibration run: the device turned through many orientations in the bore, its raw
// accelerometer and magnetometer samples fitted by ellipsoids, the result what the firmware
// applies (Eqs. 5–6). Residuals come out of the fit; nothing is set.
#include <Eigen/Core>
#include <string>
#include <vector>

#include "pmc/board/board_config.hpp"
#include "pmc/board/ellipsoid_fit.hpp"
#include "pmc/firmware/calibration.hpp"
#include "pmc/phantoms/motion.hpp"
#include "pmc/phantoms/scanner.hpp"

namespace pmc::board {

// Gyro bias against the calibrated B0 direction u in the device frame: bias = b + K·u, fitted by
// least squares over the run's static poses (the paper's attitude-dependent ±4 dps).
struct GyroBiasFit {
  bool fitted = false;
  Eigen::Matrix3d k_rad_s = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b_rad_s = Eigen::Vector3d::Zero();
  double residual_rms_dps = 0;
};

struct DeviceCalibration {
  EllipsoidFit accel;  // raw m/s² -> unit sphere (1 g)
  EllipsoidFit mag;    // raw T -> unit sphere (|B0|)
  GyroBiasFit gyro;
};

firmware::SensorCalibration to_firmware(const EllipsoidFit& fit);
firmware::Mat3 to_firmware(const Eigen::Matrix3d& m);

// Raw samples of a calibration run: `orientations` static poses spread over the sphere (a
// deterministic spiral of B0 directions, each at a different roll), `samples_per_pose` each.
struct RawVectors {
  std::vector<Eigen::Vector3d> accel_mps2;
  std::vector<Eigen::Vector3d> mag_T;
  std::vector<Eigen::Vector3d> gyro_rad_s;  // only from static poses; may be empty
};
RawVectors calibration_samples(const BoardConfig& config, const phantoms::ScannerGeometry& scanner,
                               int orientations = 200, int samples_per_pose = 3);

// Fit both sensors, and the gyro bias model when gyro samples are given (throws pmc::Error).
DeviceCalibration fit_calibration(const RawVectors& raw);
DeviceCalibration run_calibration(const BoardConfig& config,
                                  const phantoms::ScannerGeometry& scanner);

// A slow tumble (≤ 25 dps about three axes at incommensurate rates) that turns the device through
// most orientations: `pmcsim device --motion calibration --log L.csv`, then `pmcsim calibrate
// L.csv`.
phantoms::Trajectory calibration_tumble(double duration_s);

// Text file the device loads: key = values lines; written to PATH.partial then renamed.
void write_calibration(const DeviceCalibration& cal, const std::string& path);
DeviceCalibration read_calibration(const std::string& path);  // pmc::Error names path/line/key

}  // namespace pmc::board
