// pmcsim calibrate: ellipsoid fits of a device log's raw samples -> the calibration file it loads.
#include <iostream>

#include "command.hpp"
#include "pmc/board/calibration_log.hpp"
#include "pmc/core/error.hpp"

namespace {

constexpr const char* kUsage =
    "usage: pmcsim calibrate LOG.csv [-o CAL.txt] [--skip-before-s T] [--plot FIG.png]\n"
    "Fits ellipsoids (Li & Griffiths 2004) to the raw accelerometer and magnetometer counts of a\n"
    "`pmcsim device --log` file (e.g. `pmcsim device --motion calibration --duration-s 120 "
    "--scan-s 0\n"
    "--out /dev/null --log L.csv`: no gradient activity) and writes the calibration `pmcsim device "
    "--calibration CAL.txt` loads (Eqs. 5-6).\n"
    "Prints the fit residuals (RMS of |calibrated| - 1). --plot draws raw and calibrated points "
    "against\n"
    "the unit sphere (the paper's Fig. 3) with /usr/bin/python3. Default -o: calibration.txt.";

int run_calibrate(pmc::cli::Args& a) {
  const std::string out = a.get_or("-o", "calibration.txt");
  const double skip = a.get_double("--skip-before-s", -1e300);
  const std::string plot = a.get_or("--plot", "");
  a.finish();
  if (a.positionals().size() != 1) throw pmc::bad_input("calibrate: expected one LOG.csv argument");
  const auto raw = pmc::board::read_raw_log(a.positionals()[0], skip);
  const auto cal = pmc::board::fit_calibration(raw);
  pmc::board::write_calibration(cal, out);
  if (!plot.empty()) pmc::board::plot_calibration(raw, cal, plot);
  std::cout << "samples=" << cal.accel.samples << " accel_residual_rms=" << cal.accel.residual_rms
            << " mag_residual_rms=" << cal.mag.residual_rms << " out=" << out << std::endl;
  return 0;
}

}  // namespace

PMC_REGISTER_COMMAND("calibrate",
                     "fit the device's sensor calibration (ellipsoids) from a device log", kUsage,
                     {}, run_calibrate);
