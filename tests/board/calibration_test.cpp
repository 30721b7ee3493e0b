// The calibration run: fit residuals emerge from the board's noise; the fit removes the symmetric
// affine part and the offset but cannot see a rotation of the sensor axes.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>

#include "pmc/board/calibration_run.hpp"
#include "pmc/board/virtual_board.hpp"
#include "pmc/core/error.hpp"

namespace pmc::board {
namespace {

const phantoms::ScannerGeometry kScanner = phantoms::ScannerGeometry::defaults();

TEST(Calibration, CalibratableBoardIsRemoved) {
  const BoardConfig cfg = make_board_config(Imperfections::kCalibratable, 3);
  const DeviceCalibration cal = run_calibration(cfg, kScanner);
  const SensorTransforms tf = make_sensor_transforms(cfg);
  const Eigen::Matrix3d a = cal.accel.transform * tf.accel_T * kScanner.gravity_mps2;
  const Eigen::Matrix3d m = cal.mag.transform * tf.mag_T * kScanner.b0_tesla;
  EXPECT_LT((a - Eigen::Matrix3d::Identity()).norm(), 0.004) << a;
  EXPECT_LT((m - Eigen::Matrix3d::Identity()).norm(), 0.002) << m;
  EXPECT_LT((cal.accel.centre - tf.accel_offset_mps2).norm(), 0.02);
  EXPECT_LT((cal.mag.centre - tf.mag_offset_T).norm(), 1e-4);
  // Residuals come from noise and quantisation: accelerometer 400 µg/√Hz at 150 Hz ≈ 0.5 % of g.
  std::printf("fit residual rms: accel %.5f, mag %.6f (unit radius)\n", cal.accel.residual_rms,
              cal.mag.residual_rms);
  EXPECT_GT(cal.accel.residual_rms, 0.002);
  EXPECT_LT(cal.accel.residual_rms, 0.01);
  EXPECT_GT(cal.mag.residual_rms, 1e-6);
  EXPECT_LT(cal.mag.residual_rms, 2e-4);
}

TEST(Calibration, RotationOfSensorAxesStaysAfterFit) {
  const BoardConfig cfg = make_board_config(Imperfections::kAll, 3);
  const DeviceCalibration cal = run_calibration(cfg, kScanner);
  const SensorTransforms tf = make_sensor_transforms(cfg);
  const Eigen::Matrix3d m = cal.mag.transform * tf.mag_T * kScanner.b0_tesla;
  EXPECT_GT((m - Eigen::Matrix3d::Identity()).norm(), 0.005);                  // not removed
  EXPECT_LT((m.transpose() * m - Eigen::Matrix3d::Identity()).norm(), 0.002);  // but a rotation
  EXPECT_NEAR(Eigen::AngleAxisd(Eigen::Quaterniond(m).normalized()).angle() / (M_PI / 180),
              cfg.mag.nonsym_rotation_deg.norm(), 0.1);
}

TEST(Calibration, FileRoundTripAndErrors) {
  const DeviceCalibration cal =
      run_calibration(make_board_config(Imperfections::kAll, 2), kScanner);
  const std::string path = std::string(PMC_BINARY_DIR) + "/test_board_cal.txt";
  write_calibration(cal, path);
  const DeviceCalibration back = read_calibration(path);
  EXPECT_LT((back.accel.transform - cal.accel.transform).norm(), 1e-8);
  EXPECT_LT((back.mag.centre - cal.mag.centre).norm(), 1e-12);
  std::ofstream(path) << "accel_transform = 1 0 0 0 1 0 0 0 1\naccel_offset_mps2 = 0 0 x\n";
  try {
    read_calibration(path);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("accel_offset_mps2 value 'x'"), std::string::npos)
        << e.what();
  }
  std::ofstream(path) << "accel_transform = 1 0 0 0 1 0 0 0 1\naccel_offset_mps2 = 0 0 0\n";
  try {
    read_calibration(path);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("'mag_transform' missing"), std::string::npos) << e.what();
  }
  std::remove(path.c_str());
}

}  // namespace
}  // namespace pmc::board
