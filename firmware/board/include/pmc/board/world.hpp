#pragma once
// What the board's sensors physically experience at a scan time t: the device's true orientation
// (mount, creep and vibration included), its angular velocity, the specific force at its position
// and the magnetic field there. Built from a phantoms::Trajectory and phantoms::ScannerGeometry.
#include <Eigen/Core>
#include <Eigen/Geometry>

#include "pmc/board/board_config.hpp"
#include "pmc/phantoms/motion.hpp"
#include "pmc/phantoms/scanner.hpp"

namespace pmc::board {

struct WorldState {
  Eigen::Quaterniond q_scanner_from_device;     // physical (creep and vibration included)
  Eigen::Vector3d omega_device_rad_s;           // angular velocity in the device frame
  Eigen::Vector3d specific_force_scanner_mps2;  // a − g, what an accelerometer measures
  Eigen::Vector3d b0_scanner;                   // unit
  double b_magnitude_T = 3.0;                   // |B0 + gradient field| at the device
};

// The scan's gradient activity: vibration and field changes only for first_tr_s <= t < end_s.
struct ScanActivity {
  double tr_s = 0.0075;
  double start_s = 0;  // scan time of the first TR
  double end_s = 0;    // end of the last TR; end_s <= start_s: no scan activity
};

// Tilts of ScannerGeometry set from the board profile (0 unless mech.scanner_tilts): call this on
// the geometry shared with the imaging engine so both see the same B0 and gravity.
phantoms::ScannerGeometry scanner_for_board(phantoms::ScannerGeometry base, const Mechanics& mech);

class World {
 public:
  // t_power_s: scan time of power-up (−pre-roll). q_object_from_device: the mount B (v_O = B·v_D).
  World(const phantoms::Trajectory& motion, const phantoms::ScannerGeometry& scanner,
        const BoardConfig& config, const Eigen::Quaterniond& q_object_from_device,
        ScanActivity scan, double t_power_s);
  WorldState at(double t_scan_s) const;
  // A(t)·B, the truth correction is judged against (no creep, no vibration).
  Eigen::Quaterniond true_scanner_from_device(double t_scan_s) const;
  const Eigen::Vector3d& gravity_scanner_mps2() const { return gravity_mps2_; }

 private:
  Eigen::Quaterniond physical_orientation(double t_scan_s) const;
  Eigen::Vector3d device_position_m(double t_scan_s) const;
  bool scanning(double t_scan_s) const {
    return t_scan_s >= scan_.start_s && t_scan_s < scan_.end_s;
  }

  const phantoms::Trajectory& motion_;
  BoardConfig config_;
  Eigen::Quaterniond q_object_from_device_;
  ScanActivity scan_;
  double t_power_s_;
  Eigen::Vector3d b0_scanner_;
  Eigen::Vector3d gravity_mps2_;
  double b0_T_;
  Eigen::Vector3d creep_axis_;
  Eigen::Vector3d vib_axis_;
};

}  // namespace pmc::board
