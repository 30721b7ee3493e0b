// Trajectory interpolation and motion CSV I/O.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>

#include "pmc/core/error.hpp"
#include "pmc/phantoms/motion.hpp"

namespace pp = pmc::phantoms;
using V = Eigen::Vector3d;
using Q = Eigen::Quaterniond;

namespace {
constexpr double kPi = std::numbers::pi;
Q about(const V& axis, double deg) {
  return Q(Eigen::AngleAxisd(deg * kPi / 180, axis.normalized()));
}
double angle_deg(const Q& a, const Q& b) { return a.angularDistance(b) * 180 / kPi; }

std::string tmp(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("pmc_motion_test_" + name)).string();
}
void write(const std::string& path, const std::string& text) { std::ofstream(path) << text; }

std::string error_of(const std::string& text) {
  const std::string p = tmp("bad.csv");
  write(p, text);
  try {
    pp::read_motion_csv(p);
  } catch (const pmc::Error& e) {
    return e.what();
  }
  return "";
}
const std::string kHead = "t_s,qw,qx,qy,qz,dx_mm,dy_mm,dz_mm\n";
}  // namespace

TEST(Trajectory, SlerpHalfwayAndHold) {
  pp::Trajectory tr(
      {{1.0, {Q::Identity(), V(0, 0, 0)}}, {3.0, {about(V::UnitZ(), 90), V(2, 4, 6)}}});
  EXPECT_NEAR(angle_deg(tr.at(2.0).q_scanner_from_object, about(V::UnitZ(), 45)), 0, 1e-9);
  EXPECT_LT((tr.at(2.0).d_mm - V(1, 2, 3)).norm(), 1e-12);
  EXPECT_NEAR(angle_deg(tr.at(-5).q_scanner_from_object, Q::Identity()), 0, 1e-12);
  EXPECT_NEAR(angle_deg(tr.at(99).q_scanner_from_object, about(V::UnitZ(), 90)), 0, 1e-9);
  EXPECT_LT((tr.at(99).d_mm - V(2, 4, 6)).norm(), 1e-12);
}

TEST(Trajectory, SlerpTakesTheShortPathForNegatedQuaternion) {
  Q end = about(V(1, 1, 0), 40);
  Q neg(-end.w(), -end.x(), -end.y(), -end.z());
  pp::Trajectory a({{0.0, {}}, {1.0, {end, V::Zero()}}});
  pp::Trajectory b({{0.0, {}}, {1.0, {neg, V::Zero()}}});
  for (double t : {0.1, 0.5, 0.9}) {
    EXPECT_NEAR(angle_deg(a.at(t).q_scanner_from_object, b.at(t).q_scanner_from_object), 0, 1e-9);
    EXPECT_NEAR(angle_deg(b.at(t).q_scanner_from_object, Q::Identity()), 40 * t, 1e-9);
  }
}

TEST(Trajectory, ToScannerRotatesAboutTheCentre) {
  pp::Trajectory tr({{0.0, {about(V::UnitZ(), 90), V(0, 0, 1)}}}, V(10, 0, 0));
  EXPECT_LT((tr.to_scanner(V(20, 0, 0), 0) - V(10, 10, 1)).norm(), 1e-12);
  EXPECT_LT((tr.to_scanner(V(10, 0, 0), 0) - V(10, 0, 1)).norm(), 1e-12);
}

TEST(MotionCsv, RoundTripIsExact) {
  pp::Trajectory tr({{0.0, {about(V(1, 2, 3), 3), V(0.1, -0.2, 0.3)}},
                     {0.1234567, {about(V(-1, 0, 2), 17.5), V(1, 2, 3)}}},
                    V(0, -3, 4));
  const std::string p = tmp("rt.csv");
  pp::write_motion_csv(tr, p);
  EXPECT_FALSE(std::filesystem::exists(p + ".partial"));
  const auto back = pp::read_motion_csv(p);
  ASSERT_EQ(back.samples().size(), 2u);
  EXPECT_EQ(back.centre_mm(), tr.centre_mm());
  for (std::size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(back.samples()[i].t_s, tr.samples()[i].t_s);
    EXPECT_EQ(back.samples()[i].pose.d_mm, tr.samples()[i].pose.d_mm);
    EXPECT_NEAR(angle_deg(back.samples()[i].pose.q_scanner_from_object,
                          tr.samples()[i].pose.q_scanner_from_object),
                0, 1e-12);
  }
}

TEST(MotionCsv, WFirstOnDisk) {
  const std::string p = tmp("wfirst.csv");
  write(p, kHead + "0,0.7071067811865476,0,0,0.7071067811865476,0,0,0\n");
  const auto tr = pp::read_motion_csv(p);
  EXPECT_NEAR(angle_deg(tr.at(0).q_scanner_from_object, about(V::UnitZ(), 90)), 0, 1e-9);
  EXPECT_EQ(tr.centre_mm(), V::Zero());
}

TEST(MotionCsv, ErrorsNameFileLineColumnValue) {
  auto e = error_of(kHead + "0,1,0,0,0,0,0,0\n0.1,1,0,abc,0,0,0,0\n");
  EXPECT_NE(e.find("bad.csv:3"), std::string::npos) << e;
  EXPECT_NE(e.find("qy"), std::string::npos) << e;
  EXPECT_NE(e.find("abc"), std::string::npos) << e;
  e = error_of(kHead + "0,1.01,0,0,0,0,0,0\n");
  EXPECT_NE(e.find(":2"), std::string::npos) << e;
  EXPECT_NE(e.find("norm"), std::string::npos) << e;
  EXPECT_NE(error_of(kHead + "0,1,0,0,0,nan,0,0\n").find("dx_mm"), std::string::npos);
  e = error_of(kHead + "0,1,0,0,0,0,0,0\n0,1,0,0,0,0,0,0\n");
  EXPECT_NE(e.find("t_s"), std::string::npos) << e;
  EXPECT_NE(e.find(":3"), std::string::npos) << e;
  EXPECT_NE(error_of(kHead + "0,1,0,0,0,0,0\n").find("8 columns"), std::string::npos);
  EXPECT_NE(error_of("").find("no data rows"), std::string::npos);
  EXPECT_NE(error_of(kHead).find("no data rows"), std::string::npos);
  EXPECT_NE(error_of("t,w,x\n").find("header"), std::string::npos);
  EXPECT_NE(error_of("# centre_mm=1,2\n" + kHead + "0,1,0,0,0,0,0,0\n").find("centre_mm"),
            std::string::npos);
  EXPECT_THROW(pp::read_motion_csv(tmp("does-not-exist.csv")), pmc::Error);
  // Accepted: |q| within 1e-3 (renormalised).
  EXPECT_EQ(error_of(kHead + "0,1.0009,0,0,0,0,0,0\n"), "");
}

TEST(MotionCsv, UnwritableOutputLeavesNoFile) {
  pp::Trajectory tr(std::vector<pp::PoseSample>{pp::PoseSample{0.0, {}}});
  EXPECT_THROW(pp::write_motion_csv(tr, "/nonexistent-dir/x.csv"), pmc::Error);
}

TEST(Scenarios, StationaryIsIdentity) {
  const auto tr = pp::make_scenario("stationary", 10.0);
  for (double t : {0.0, 5.0, 10.0})
    EXPECT_NEAR(angle_deg(tr.at(t).q_scanner_from_object, Q::Identity()), 0, 1e-12);
  EXPECT_THROW(pp::make_scenario("nope", 10.0), pmc::Error);
  EXPECT_THROW(pp::make_scenario("stationary", -1.0), pmc::Error);
}
