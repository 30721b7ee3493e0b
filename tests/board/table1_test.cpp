// Table I with the default imperfections (--imperfections all): the relative rotation the sensor
// reports over the final-orientation window against the truth. Reported, with sanity bounds only;
// the tight bounds are the calibratable ones in test_accuracy.cpp.
#include <gtest/gtest.h>

#include <cstdio>

#include "board_util.hpp"

namespace pmc::board {
namespace {

struct Rel {
  double angle_deg;
  Eigen::Vector3d axis;
};

Rel mean_relative(const test::Record& r, bool estimate, double t_from) {
  Eigen::Vector4d acc = Eigen::Vector4d::Zero();  // quaternion average (all near each other)
  for (std::size_t i = r.index_at(t_from); i < r.packets.size(); ++i) {
    const Eigen::Quaterniond q =
        estimate ? r.est(i) * r.est(r.i0).conjugate() : r.truth(i) * r.truth(r.i0).conjugate();
    Eigen::Vector4d v(q.w(), q.x(), q.y(), q.z());
    if (v(0) < 0) v = -v;
    acc += v;
  }
  acc.normalize();
  const Eigen::AngleAxisd aa(Eigen::Quaterniond(acc(0), acc(1), acc(2), acc(3)));
  return {aa.angle() / test::kDeg, aa.axis()};
}

void table(Imperfections imp, double max_angle_diff_deg, double max_axis_offset_deg) {
  std::printf("--imperfections %s (scan 40 s, move at ~2.2 s, window 6 s .. end)\n",
              to_string(imp).c_str());
  std::printf(
      "test  truth deg [axis]                     sensor deg [axis]                    d_angle  "
      "axis_off\n");
  for (int k = 0; k < 5; ++k) {
    const std::string name = "fig8-test" + std::to_string(k);
    const auto traj = phantoms::make_scenario(name, 40.0, 1);
    DeviceConfig cfg = DeviceConfig::defaults(imp, 1 + unsigned(k));
    cfg.scan = {0.010, 0.0, 40.0};  // Fig 8's TR 10 ms
    const auto r = test::run(cfg, traj, 40.0);
    const Rel t = mean_relative(r, false, 6.0), s = mean_relative(r, true, 6.0);
    const double axis_off = std::acos(std::clamp(t.axis.dot(s.axis), -1.0, 1.0)) / test::kDeg;
    std::printf("%d     %6.2f (%6.3f,%6.3f,%6.3f)   %6.2f (%6.3f,%6.3f,%6.3f)   %+6.3f   %5.2f\n",
                k, t.angle_deg, t.axis(0), t.axis(1), t.axis(2), s.angle_deg, s.axis(0), s.axis(1),
                s.axis(2), s.angle_deg - t.angle_deg, axis_off);
    EXPECT_LT(std::abs(s.angle_deg - t.angle_deg), max_angle_diff_deg) << name;
    EXPECT_LT(axis_off, max_axis_offset_deg) << name;
  }
}

TEST(TableI, DefaultImperfections) { table(Imperfections::kAll, 1.5, 5.0); }
TEST(TableI, CalibratableOnly) { table(Imperfections::kCalibratable, 0.3, 1.0); }

}  // namespace
}  // namespace pmc::board
