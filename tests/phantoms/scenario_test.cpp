// Built-in motion scenarios: Table I's rotations, Fig 9's move statistics, through-slab's
// translation and nod, timing scaling, determinism, and the pineapple staying inside the phase FOV
// and the slab in every pose.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <utility>

#include "pmc/core/error.hpp"
#include "pmc/phantoms/motion.hpp"
#include "pmc/phantoms/phantom.hpp"

namespace pp = pmc::phantoms;
using V = Eigen::Vector3d;
using Q = Eigen::Quaterniond;

namespace {
constexpr double kRad2Deg = 180 / std::numbers::pi;
double angle_deg(const Q& a, const Q& b) { return a.angularDistance(b) * kRad2Deg; }

struct Moves {
  int large = 0, small = 0;
  double peak_rate_dps = 0;
};

// Segments the trajectory into moves (angular rate above 0.5 dps) and sizes each one by the
// angle between the held orientations before and after it.
Moves count_moves(const pp::Trajectory& tr) {
  Moves m;
  const auto& s = tr.samples();
  bool moving = false;
  Q start = s.front().pose.q_scanner_from_object;
  for (std::size_t i = 1; i < s.size(); ++i) {
    const double rate =
        angle_deg(s[i - 1].pose.q_scanner_from_object, s[i].pose.q_scanner_from_object) /
        (s[i].t_s - s[i - 1].t_s);
    m.peak_rate_dps = std::max(m.peak_rate_dps, rate);
    if (!moving && rate > 0.5) {
      moving = true;
      start = s[i - 1].pose.q_scanner_from_object;
    } else if (moving && rate <= 0.5) {
      moving = false;
      const double a = angle_deg(start, s[i].pose.q_scanner_from_object);
      if (a >= 7.0)
        ++m.large;
      else if (a >= 2.5)
        ++m.small;
    }
  }
  return m;
}
}  // namespace

TEST(Scenarios, Fig8ReachesTableOneRotations) {
  struct Row {
    double angle_deg;
    V axis;
  };
  const Row rows[5] = {{13.56, V(-0.064, 0.110, -0.992)},
                       {28.59, V(0.006, -0.193, 0.981)},
                       {28.46, V(-0.304, 0.359, -0.883)},
                       {4.08, V(-0.018, 1, 0.012)},
                       {14.96, V(0.004, -1, -0.011)}};
  for (int test = 0; test < 5; ++test) {
    const std::string name = "fig8-test" + std::to_string(test);
    const auto tr = pp::make_scenario(name, 145.9);
    EXPECT_EQ(pp::scenario_nominal_duration_s(name), 145.9);
    const Q expected(
        Eigen::AngleAxisd(rows[test].angle_deg / kRad2Deg, rows[test].axis.normalized()));
    const double tol = test <= 2 ? 0.3 : 1e-9;  // hand-held tests carry ~0.1° of tremor
    EXPECT_NEAR(angle_deg(tr.at(140.0).q_scanner_from_object, expected), 0, tol) << name;
    EXPECT_NEAR(angle_deg(tr.at(7.5).q_scanner_from_object, Q::Identity()), 0, tol) << name;
    // The move happens between 8 s and 10 s and takes ~1–2 s.
    EXPECT_GT(angle_deg(tr.at(10.0).q_scanner_from_object, Q::Identity()),
              rows[test].angle_deg - 0.3)
        << name;
    EXPECT_EQ(tr.centre_mm(), pp::scenario_pivot_mm());
  }
}

TEST(Scenarios, HandHeldTestsHaveTremorAndWobblerTestsDoNot) {
  auto jitter = [](const pp::Trajectory& tr) {
    double max_dev = 0;
    for (double t = 20; t < 21; t += 0.005)
      max_dev = std::max(
          max_dev, angle_deg(tr.at(t).q_scanner_from_object, tr.at(20).q_scanner_from_object));
    return max_dev;
  };
  const double hand = jitter(pp::make_scenario("fig8-test0", 145.9, 3));
  EXPECT_GT(hand, 0.04);
  EXPECT_LT(hand, 0.5);
  EXPECT_LT(jitter(pp::make_scenario("fig8-test3", 145.9, 3)), 1e-9);
}

TEST(Scenarios, TimingScalesWithScanLength) {
  const double T = 7.7, t_move = 8.0 / 145.9 * T;
  const auto tr = pp::make_scenario("fig8-test4", T);
  EXPECT_LT(angle_deg(tr.at(0.99 * t_move).q_scanner_from_object, Q::Identity()), 1e-9);
  EXPECT_NEAR(angle_deg(tr.at(T).q_scanner_from_object, Q::Identity()), 14.96, 1e-6);
  EXPECT_NEAR(tr.samples().back().t_s, T, 1e-12);
  const auto sev = pp::make_scenario("fig9-severe", 2 * 54.7);
  const Moves m = count_moves(sev);
  EXPECT_EQ(m.large, 26);
  EXPECT_EQ(m.small, 40);
}

TEST(Scenarios, Fig9SevereMatchesThePaper) {
  const auto tr = pp::make_scenario("fig9-severe", 54.7);
  const Moves m = count_moves(tr);
  std::printf("fig9-severe: %d changes >= 7 deg, %d of 2.5-7 deg, peak %.1f dps\n", m.large,
              m.small, m.peak_rate_dps);
  EXPECT_EQ(m.large, 26);
  EXPECT_EQ(m.small, 40);
  EXPECT_GT(m.peak_rate_dps, 15);
  EXPECT_LT(m.peak_rate_dps, 25);
  // All moves within 50 s of the scan, which starts still.
  EXPECT_LT(angle_deg(tr.at(1.9).q_scanner_from_object, Q::Identity()), 1e-12);
}

TEST(Scenarios, Fig9LevelsGrowFromMildToSevere) {
  double previous_peak = 0;
  int previous_changes = 0;
  for (const char* name : {"fig9-mild", "fig9-moderate", "fig9-strong", "fig9-severe"}) {
    const auto tr = pp::make_scenario(name, 54.7);
    double peak_angle = 0;
    for (const auto& s : tr.samples())
      peak_angle = std::max(peak_angle, angle_deg(s.pose.q_scanner_from_object, Q::Identity()));
    const Moves m = count_moves(tr);
    std::printf("%s: peak rate %.1f dps, max angle %.1f deg, %d large + %d small changes\n", name,
                m.peak_rate_dps, peak_angle, m.large, m.small);
    EXPECT_GT(m.peak_rate_dps, previous_peak);
    EXPECT_GE(m.large + m.small, previous_changes);
    previous_peak = m.peak_rate_dps;
    previous_changes = m.large + m.small;
  }
}

TEST(Scenarios, WobbleAndPhysio) {
  const auto w = pp::make_scenario("wobble", 54.7);
  double max_angle = 0, max_rate = 0;
  const auto& s = w.samples();
  for (std::size_t i = 1; i < s.size(); ++i) {
    max_angle = std::max(max_angle, angle_deg(s[i].pose.q_scanner_from_object, Q::Identity()));
    max_rate = std::max(
        max_rate, angle_deg(s[i].pose.q_scanner_from_object, s[i - 1].pose.q_scanner_from_object) /
                      (s[i].t_s - s[i - 1].t_s));
  }
  EXPECT_NEAR(max_angle, 15, 0.05);
  EXPECT_NEAR(max_rate, 20, 0.5);
  // wobble-oblique: ±15° at 0.2 Hz about (1,1,1)/√3, every pose on that axis.
  const auto wo = pp::make_scenario("wobble-oblique", 54.7);
  double wo_angle = 0, off_axis = 0;
  for (const auto& p : wo.samples()) {
    wo_angle = std::max(wo_angle, angle_deg(p.pose.q_scanner_from_object, Q::Identity()));
    const Eigen::Vector3d v = p.pose.q_scanner_from_object.vec();
    if (v.norm() > 1e-9)
      off_axis =
          std::max(off_axis, v.normalized().cross(Eigen::Vector3d(1, 1, 1).normalized()).norm());
  }
  EXPECT_NEAR(wo_angle, 15, 0.05);
  EXPECT_LT(off_axis, 1e-9);
  EXPECT_NEAR(angle_deg(wo.at(2.5).q_scanner_from_object, Q::Identity()), 0, 1e-6);  // half period
  // The peak, between two of the 20 ms samples (interpolated: 15·(1 − cos(2π·0.2·0.01)) ≈ 1.2e-3°).
  EXPECT_NEAR(angle_deg(wo.at(1.25).q_scanner_from_object, Q::Identity()), 15, 2e-3);
  const auto ph = pp::make_scenario("physio", 54.7, 2);
  double pp_deg = 0;
  for (std::size_t i = 0; i < ph.samples().size(); i += 7)
    for (std::size_t j = i + 1; j < ph.samples().size(); j += 11)
      pp_deg = std::max(pp_deg, angle_deg(ph.samples()[i].pose.q_scanner_from_object,
                                          ph.samples()[j].pose.q_scanner_from_object));
  std::printf("physio: %.3f deg peak to peak\n", pp_deg);
  EXPECT_GT(pp_deg, 0.10);
  EXPECT_LT(pp_deg, 0.18);
}

TEST(Scenarios, DeterministicForASeed) {
  for (const auto& name : pp::scenario_names()) {
    const auto a = pp::make_scenario(name, 30.0, 5), b = pp::make_scenario(name, 30.0, 5);
    ASSERT_EQ(a.samples().size(), b.samples().size()) << name;
    for (std::size_t i = 0; i < a.samples().size(); ++i)
      ASSERT_EQ(a.samples()[i].pose.q_scanner_from_object.coeffs(),
                b.samples()[i].pose.q_scanner_from_object.coeffs());
  }
  const auto c = pp::make_scenario("fig9-moderate", 54.7, 1),
             d = pp::make_scenario("fig9-moderate", 54.7, 2);
  EXPECT_GT(angle_deg(c.at(30).q_scanner_from_object, d.at(30).q_scanner_from_object), 0.1);
}

// Every pose a scenario visits keeps every part of the pineapple (its primitives' exact posed
// bounds) inside the 160 mm phase FOV (Y) and the 128 mm slab (Z) centred at the isocentre. 128 mm
// is also the partition FOV of quick and fig9: through-slab, meant to cross the edges of the 80 mm
// slab of protocols/*-thin-slab.toml, is held to it as well (and no scenario is exempt).
TEST(Scenarios, PineappleStaysInsideFovAndSlab) {
  const pp::Phantom ph = pp::make_phantom("pineapple");
  for (const auto& name : pp::scenario_names()) {
    const auto tr = pp::make_scenario(name, pp::scenario_nominal_duration_s(name));
    double y_max = 0, z_max = 0;
    for (const auto& s : tr.samples()) {
      const Eigen::Matrix3d A = s.pose.q_scanner_from_object.toRotationMatrix();
      for (const auto& prim : ph.primitives) {
        if (prim.tissue == 0 || prim.tissue == ph.label_of("cavity")) continue;
        pp::Primitive posed = prim;
        posed.centre_mm = A * (prim.centre_mm - tr.centre_mm()) + tr.centre_mm() + s.pose.d_mm;
        posed.R_object_from_local = A * prim.R_object_from_local;
        const auto box = posed.bounds_mm();
        y_max = std::max({y_max, box.max().y(), -box.min().y()});
        z_max = std::max({z_max, box.max().z(), -box.min().z()});
      }
    }
    std::printf("%-14s max |y| %.1f mm (limit 80), max |z| %.1f mm (limit 64)\n", name.c_str(),
                y_max, z_max);
    EXPECT_LT(y_max, 80.0) << name;
    EXPECT_LT(z_max, 64.0) << name;
  }
}

// Timing on the nominal 12 s and on the scans it is run with (quick 7.68 s, fig9 54.72 s): every
// time below is nominal × duration_s / 12.
TEST(Scenarios, ThroughSlabTranslatesAlongZThenNodsAboutX) {
  EXPECT_EQ(pp::scenario_nominal_duration_s("through-slab"), 12.0);
  const Q nod(Eigen::AngleAxisd(10 / kRad2Deg, V::UnitX()));
  for (const double T : {12.0, 7.68, 54.72}) {
    const double k = T / 12.0;
    const auto tr = pp::make_scenario("through-slab", T);
    EXPECT_EQ(tr.centre_mm(), pp::scenario_pivot_mm());
    const auto& s = tr.samples();
    EXPECT_EQ(s.front().t_s, 0);
    EXPECT_NEAR(s.back().t_s, T, 1e-12);
    int held_shift = 0, held_nod = 0;
    for (std::size_t i = 0; i < s.size(); ++i) {
      if (i > 0) {
        EXPECT_LE(s[i].t_s - s[i - 1].t_s, 0.01 * k + 1e-12);
      }
      const double t = s[i].t_s / k;  // nominal time
      const V d = s[i].pose.d_mm;
      const Q& q = s[i].pose.q_scanner_from_object;
      EXPECT_EQ(d.x(), 0);
      EXPECT_EQ(d.y(), 0);
      if (t >= 2.5 && t <= 4.5) {
        ++held_shift;
        EXPECT_NEAR(d.z(), 10, 1e-9) << t;
      } else if (t <= 2.0 || t >= 5.0) {
        EXPECT_NEAR(d.z(), 0, 1e-9) << t;
      } else {
        EXPECT_GE(d.z(), 0);
        EXPECT_LE(d.z(), 10);
      }
      if (t >= 7.5 && t <= 9.5) {
        ++held_nod;
        EXPECT_NEAR(angle_deg(q, nod), 0, 1e-9) << t;
      } else if (t <= 7.0 || t >= 10.0) {
        EXPECT_NEAR(angle_deg(q, Q::Identity()), 0, 1e-9) << t;
      } else {
        EXPECT_LE(angle_deg(q, Q::Identity()), 10 + 1e-9);
        EXPECT_NEAR(angle_deg(q, Q::Identity()) + angle_deg(q, nod), 10, 1e-9) << t;
      }
    }
    EXPECT_GT(held_shift, 150);  // 2 s of nominal time at ≤ 10 ms steps
    EXPECT_GT(held_nod, 150);
    // Halfway through each move (minimum jerk is symmetric): 5 mm, 5°.
    EXPECT_NEAR(tr.at(2.25 * k).d_mm.z(), 5, 1e-2);
    EXPECT_NEAR(tr.at(4.75 * k).d_mm.z(), 5, 1e-2);
    EXPECT_NEAR(angle_deg(tr.at(7.25 * k).q_scanner_from_object, Q::Identity()), 5, 1e-2);
    EXPECT_NEAR(angle_deg(tr.at(9.75 * k).q_scanner_from_object, Q::Identity()), 5, 1e-2);
    // The moves start at 2 s and 7 s nominal: nothing just before, something just after.
    EXPECT_NEAR(tr.at(1.98 * k).d_mm.z(), 0, 1e-12);
    EXPECT_GT(tr.at(2.05 * k).d_mm.z(), 0.05);
    EXPECT_NEAR(angle_deg(tr.at(6.98 * k).q_scanner_from_object, Q::Identity()), 0, 1e-12);
    EXPECT_GT(angle_deg(tr.at(7.05 * k).q_scanner_from_object, Q::Identity()), 0.05);
  }
}

// The pineapple (±51.9 mm along z at rest) already reaches past an 80 mm slab's edges (±40 mm);
// the translation carries 10 mm more of it across the upper edge and back.
TEST(Scenarios, ThroughSlabCrossesTheThinSlabEdges) {
  const pp::Phantom ph = pp::make_phantom("pineapple");
  const auto tr = pp::make_scenario("through-slab", 12.0);
  auto z_range = [&](const pp::Pose& pose) {
    const Eigen::Matrix3d A = pose.q_scanner_from_object.toRotationMatrix();
    double lo = 1e9, hi = -1e9;
    for (const auto& prim : ph.primitives) {
      if (prim.tissue == 0 || prim.tissue == ph.label_of("cavity")) continue;
      pp::Primitive posed = prim;
      posed.centre_mm = A * (prim.centre_mm - tr.centre_mm()) + tr.centre_mm() + pose.d_mm;
      posed.R_object_from_local = A * prim.R_object_from_local;
      lo = std::min(lo, posed.bounds_mm().min().z());
      hi = std::max(hi, posed.bounds_mm().max().z());
    }
    return std::pair{lo, hi};
  };
  const auto still = z_range(tr.at(1.0)), shifted = z_range(tr.at(3.5));
  EXPECT_LT(still.first, -40);
  EXPECT_GT(still.second, 40);
  EXPECT_NEAR(shifted.first - still.first, 10, 1e-9);
  EXPECT_NEAR(shifted.second - still.second, 10, 1e-9);
  EXPECT_LT(shifted.second, 64);
}

TEST(Scenarios, ThroughSlabBadDurationIsOneLine) {
  for (const double T : {0.0, -12.0, std::nan(""), std::numeric_limits<double>::infinity()}) {
    try {
      pp::make_scenario("through-slab", T);
      ADD_FAILURE() << "no error for " << T;
    } catch (const pmc::Error& e) {
      const std::string m = e.what();
      EXPECT_EQ(e.kind(), pmc::ErrorKind::kBadInput);
      EXPECT_EQ(m.rfind("motion: duration_s=", 0), 0u) << m;
      EXPECT_NE(m.find("must be > 0"), std::string::npos) << m;
      EXPECT_EQ(m.find('\n'), std::string::npos) << m;
    }
  }
}

TEST(Scenarios, BadInput) {
  EXPECT_THROW(pp::make_scenario("fig8-test5", 10), pmc::Error);
  EXPECT_THROW(pp::make_scenario("fig9-severe", 0), pmc::Error);
  EXPECT_THROW(pp::make_scenario("wobble", std::nan("")), pmc::Error);
  EXPECT_THROW(pp::scenario_nominal_duration_s("nope"), pmc::Error);
  try {
    pp::make_scenario("nope", 1);
  } catch (const pmc::Error& e) {
    EXPECT_NE(std::string(e.what()).find("fig9-severe"), std::string::npos);
  }
}
