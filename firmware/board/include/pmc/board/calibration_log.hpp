#pragma once
// `pmcsim calibrate`: raw samples from a device log, the fit, and the Fig. 3 plot.
#include <string>

#include "pmc/board/calibration_run.hpp"

namespace pmc::board {

// Raw accelerometer and magnetometer counts (columns raw_ax..raw_mz) of a `pmcsim device --log`
// file, in m/s² and T; rows with t_s < skip_before_s are ignored. Errors name file, line, column.
RawVectors read_raw_log(const std::string& path, double skip_before_s = -1e300);

// Writes PNG via /usr/bin/python3 scripts/plot_calibration.py: raw (scaled by the fit's mean
// radius) and calibrated points of both sensors against the unit sphere. The points go to
// PNG.points.csv.
void plot_calibration(const RawVectors& raw, const DeviceCalibration& cal,
                      const std::string& png_path);

}  // namespace pmc::board
