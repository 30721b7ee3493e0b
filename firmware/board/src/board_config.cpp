#include "pmc/board/board_config.hpp"

#include "pmc/core/error.hpp"

namespace pmc::board {

Imperfections parse_imperfections(const std::string& text) {
  if (text == "all") return Imperfections::kAll;
  if (text == "calibratable") return Imperfections::kCalibratable;
  if (text == "none") return Imperfections::kNone;
  throw bad_input("--imperfections: '" + text + "' is not one of all, calibratable, none");
}

std::string to_string(Imperfections imp) {
  switch (imp) {
    case Imperfections::kAll:
      return "all";
    case Imperfections::kCalibratable:
      return "calibratable";
    case Imperfections::kNone:
      return "none";
  }
  return "all";
}

namespace {

// What a calibration fit cannot see or a scan cannot remove.
void drop_uncalibratable(BoardConfig* c) {
  c->accel.nonsym_rotation_deg.setZero();
  c->mag.nonsym_rotation_deg.setZero();
  c->mech.misalignment = false;
  c->mech.creep = false;
  c->mech.compliance = false;
  c->mech.clock_error = false;
  c->mech.scanner_tilts = false;
}

void drop_everything(BoardConfig* c) {
  drop_uncalibratable(c);
  c->accel = AccelPhysics{};
  c->accel.noise = c->accel.quantisation = c->accel.range = c->accel.affine = false;
  c->accel.kinematic = true;  // physics, not an imperfection: the device really accelerates
  c->accel.lpf_delay = false;
  c->gyro.noise = c->gyro.quantisation = c->gyro.range = c->gyro.turn_on_bias = false;
  c->gyro.bias_instability = c->gyro.orientation_bias = c->gyro.scale_cross = c->gyro.lpf_delay =
      false;
  c->mag.noise = c->mag.quantisation = c->mag.range = c->mag.affine = c->mag.gradient_field = false;
  c->mech.vibration = false;
}

}  // namespace

BoardConfig make_board_config(Imperfections imp, std::uint64_t seed) {
  BoardConfig c;
  c.seed = seed;
  if (imp == Imperfections::kCalibratable) drop_uncalibratable(&c);
  if (imp == Imperfections::kNone) drop_everything(&c);
  return c;
}

}  // namespace pmc::board
