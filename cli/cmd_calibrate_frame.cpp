// pmcsim calibrate-frame: the sensor-to-scanner frame X from pairs of relative rotations.
#include <cstdio>
#include <string>

#include "command.hpp"
#include "pmc/core/error.hpp"
#include "pmc/recon/frame_calibration.hpp"

namespace {

constexpr const char* kUsage =
    "usage: pmcsim calibrate-frame PAIRS.csv [-o FRAME.txt]\n"
    "Fits the rotation X from the tracker's reference frame to the gradient frame, A_reg =\n"
    "X*B_sensor*X^T, from pairs of relative rotations (closed form: Kabsch/SVD on the rotation\n"
    "vectors). PAIRS.csv: header "
    "sensor_qw,sensor_qx,sensor_qy,sensor_qz,reg_qw,reg_qx,reg_qy,reg_qz\n"
    "then one pair per row (unit quaternions, w first), e.g. `pmcsim reproduce fig8`'s\n"
    "frame_pairs.csv. Needs two pairs whose axes differ by >= 5 deg, each rotation >= 1 deg.\n"
    "Writes FRAME.txt (one line qw qx qy qz, the residuals as # comments), which `pmcsim scan\n"
    "--frame`, `pmcsim device --frame` and `pmcsim reproduce --frame` load. stdout, one line:\n"
    "pairs=N frame_qw= frame_qx= frame_qy= frame_qz= angle_deg= axis_spread_deg= "
    "residual_rms_deg=\n"
    "residual_max_deg= residual_deg=r1;r2;... out=FRAME.txt (docs/frame-calibration.md).\n"
    "Default -o: frame.txt.";

int run_calibrate_frame(pmc::cli::Args& a) {
  const std::string out = a.get_or("-o", "frame.txt");
  a.finish();
  if (a.positionals().size() != 1)
    throw pmc::bad_input("calibrate-frame: expected one PAIRS.csv argument, got " +
                         std::to_string(a.positionals().size()));
  const auto pairs = pmc::recon::read_pairs(a.positionals()[0]);
  const auto fit = pmc::recon::fit_frame(pairs);
  pmc::recon::write_frame(out, fit);
  std::string residuals;
  char buf[64];
  for (double r : fit.residual_deg) {
    std::snprintf(buf, sizeof buf, "%s%.4f", residuals.empty() ? "" : ";", r);
    residuals += buf;
  }
  const double angle = pmc::recon::rotation_vector(fit.x).norm() * 180.0 / M_PI;
  std::printf(
      "pairs=%zu frame_qw=%.9f frame_qx=%.9f frame_qy=%.9f frame_qz=%.9f angle_deg=%.4f "
      "axis_spread_deg=%.2f residual_rms_deg=%.4f residual_max_deg=%.4f residual_deg=%s out=%s\n",
      pairs.size(), fit.x.w(), fit.x.x(), fit.x.y(), fit.x.z(), angle, fit.axis_spread_deg,
      fit.rms_deg, fit.max_deg, residuals.c_str(), out.c_str());
  return 0;
}

}  // namespace

PMC_REGISTER_COMMAND("calibrate-frame",
                     "fit the sensor-to-scanner frame X from sensor/registration rotation pairs",
                     kUsage, {}, run_calibrate_frame);
