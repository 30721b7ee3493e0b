// The sensor-to-scanner frame fit (recon/frame_calibration.hpp): recovery of a known X from
// synthetic pairs, its conditioning rule, and the PAIRS.csv / FRAME.txt readers and writers.
// Expectations are built with rotation matrices (Eigen::AngleAxisd), not with the fit's quaternion
// code.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "pmc/core/error.hpp"
#include "pmc/recon/frame_calibration.hpp"

namespace {

namespace fs = std::filesystem;
using pmc::recon::RotationPair;

constexpr double kDeg = M_PI / 180.0;

Eigen::Matrix3d rot(double angle_deg, const Eigen::Vector3d& axis) {
  return Eigen::AngleAxisd(angle_deg * kDeg, axis.normalized()).toRotationMatrix();
}

// Geodesic angle between two rotation matrices, degrees: atan2 of the skew part's size (sin θ)
// and the trace's (cos θ), precise near 0 where acos of the trace is not.
double angle_between_deg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  const Eigen::Matrix3d d = a * b.transpose();
  const Eigen::Vector3d s(d(2, 1) - d(1, 2), d(0, 2) - d(2, 0), d(1, 0) - d(0, 1));
  return std::atan2(s.norm() / 2.0, (d.trace() - 1.0) / 2.0) / kDeg;
}

Eigen::Vector3d random_unit(std::mt19937& rng) {
  std::normal_distribution<double> n(0, 1);
  return Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
}

// n pairs whose sensor axes spread over the sphere, angles in [lo, hi] deg, A = X·B·Xᵀ as
// matrices, A perturbed by a rotation of noise_deg about a random axis.
std::vector<RotationPair> synthetic(const Eigen::Matrix3d& x, int n, double noise_deg,
                                    std::mt19937& rng, double lo = 30, double hi = 60) {
  std::uniform_real_distribution<double> angle(lo, hi);
  std::vector<RotationPair> out;
  for (int i = 0; i < n; ++i) {
    const Eigen::Matrix3d b = rot(angle(rng), random_unit(rng));
    const Eigen::Matrix3d a = rot(noise_deg, random_unit(rng)) * x * b * x.transpose();
    out.push_back({Eigen::Quaterniond(b), Eigen::Quaterniond(a)});
  }
  return out;
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const pmc::Error& e) {
    EXPECT_EQ(e.kind(), pmc::ErrorKind::kBadInput) << e.what();
    return e.what();
  }
  ADD_FAILURE() << "no pmc::Error thrown";
  return {};
}

void expect_one_line(const std::string& msg, const std::string& needle) {
  EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
  EXPECT_NE(msg.find(needle), std::string::npos) << "'" << needle << "' not in: " << msg;
}

fs::path temp_file(const std::string& name, const std::string& text) {
  const fs::path dir = fs::temp_directory_path() / "pmc_frame_calibration_test";
  fs::create_directories(dir);
  const fs::path p = dir / name;
  std::ofstream(p) << text;
  return p;
}

}  // namespace

TEST(FrameFit, RecoversRandomFramesNoiseFree) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 20; ++trial) {
    std::uniform_real_distribution<double> big(1, 170);
    const Eigen::Matrix3d x = rot(big(rng), random_unit(rng));
    for (int n : {3, 4, 5, 6}) {
      const auto pairs = synthetic(x, n, 0.0, rng);
      const auto fit = pmc::recon::fit_frame(pairs);
      EXPECT_LT(angle_between_deg(fit.x.toRotationMatrix(), x), 1e-9) << trial << " n=" << n;
      ASSERT_EQ(fit.residual_deg.size(), std::size_t(n));
      for (double r : fit.residual_deg) EXPECT_LT(r, 1e-9);
      EXPECT_GE(fit.x.w(), 0.0);
    }
  }
}

// Two pairs span only a plane of rotation vectors: the determinant-fixed SVD still gives X.
TEST(FrameFit, TwoNonParallelPairsDetermineX) {
  const Eigen::Matrix3d x = rot(40, {0.3, -1, 0.5});
  const Eigen::Matrix3d b1 = rot(20, {1, 0, 0}), b2 = rot(15, {0.2, 1, 0});
  const std::vector<RotationPair> pairs = {
      {Eigen::Quaterniond(b1), Eigen::Quaterniond(Eigen::Matrix3d(x * b1 * x.transpose()))},
      {Eigen::Quaterniond(b2), Eigen::Quaterniond(Eigen::Matrix3d(x * b2 * x.transpose()))}};
  EXPECT_LT(angle_between_deg(pmc::recon::fit_frame(pairs).x.toRotationMatrix(), x), 1e-9);
}

// The X error scales as noise / angle / √(pairs): with 0.01 deg on each registration rotation, 6
// pairs of 60–90 deg stay within 0.01 deg (of 30–60 deg the worst of 20 frames was 0.012 deg,
// docs/frame-calibration.md).
TEST(FrameFit, RecoversXWithinAHundredthOfADegreeUnderNoise) {
  std::mt19937 rng(11);
  double worst = 0;
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::Matrix3d x = rot(5 + 7.0 * trial, random_unit(rng));
    const auto fit = pmc::recon::fit_frame(synthetic(x, 6, 0.01, rng, 60, 90));
    const double err = angle_between_deg(fit.x.toRotationMatrix(), x);
    worst = std::max(worst, err);
    EXPECT_LE(err, 0.01) << trial;
    EXPECT_LE(fit.max_deg, 0.03) << trial;  // the residual is the noise, about 0.01 deg
  }
  std::printf("FrameFit: 6 pairs, 0.01 deg noise: worst X error %.4f deg over 20 frames\n", worst);
}

// A sensor turning less than the registration (mount compliance): X still comes out, the residual
// is the angle deficit, which conjugation cannot change.
TEST(FrameFit, AngleDeficitStaysInTheResidual) {
  const Eigen::Matrix3d x = rot(2, {1, 1, 0});
  std::vector<RotationPair> pairs;
  const Eigen::Vector3d axes[3] = {{0, 0, 1}, {1, 0, 0}, {0, 1, 0.3}};
  for (const auto& ax : axes) {
    const Eigen::Matrix3d b = rot(19.7, ax);                      // 1.5 % less
    const Eigen::Matrix3d a = x * rot(20.0, ax) * x.transpose();  // than the object
    pairs.push_back({Eigen::Quaterniond(b), Eigen::Quaterniond(a)});
  }
  const auto fit = pmc::recon::fit_frame(pairs);
  EXPECT_LT(angle_between_deg(fit.x.toRotationMatrix(), x), 1e-9);
  for (double r : fit.residual_deg) EXPECT_NEAR(r, 0.3, 1e-9);
}

TEST(FrameFit, ParallelAxesAreOneLineError) {
  const Eigen::Matrix3d b1 = rot(10, {0, 0, 1}), b2 = rot(25, {0, 0.02, 1});  // 1.1 deg apart
  const std::vector<RotationPair> pairs = {{Eigen::Quaterniond(b1), Eigen::Quaterniond(b1)},
                                           {Eigen::Quaterniond(b2), Eigen::Quaterniond(b2)}};
  expect_one_line(error_of([&] { pmc::recon::fit_frame(pairs); }), "parallel");
  // Anti-parallel is parallel too: +θ about −a is −θ about a.
  const Eigen::Matrix3d b3 = rot(10, {0, 0, -1});
  expect_one_line(
      error_of([&] {
        pmc::recon::fit_frame({pairs[0], {Eigen::Quaterniond(b3), Eigen::Quaterniond(b3)}});
      }),
      "parallel");
}

TEST(FrameFit, TooFewOrTooSmallRotationsAreOneLineErrors) {
  const Eigen::Matrix3d b = rot(10, {0, 0, 1});
  const RotationPair p{Eigen::Quaterniond(b), Eigen::Quaterniond(b)};
  expect_one_line(error_of([&] { pmc::recon::fit_frame({p}); }), "need at least two");
  expect_one_line(error_of([&] { pmc::recon::fit_frame({}); }), "need at least two");
  const Eigen::Matrix3d tiny = rot(0.5, {1, 0, 0});
  expect_one_line(
      error_of([&] {
        pmc::recon::fit_frame({p, {Eigen::Quaterniond(tiny), Eigen::Quaterniond(tiny)}});
      }),
      "pair 2 rotates 0.5 deg");
}

TEST(FrameFiles, PairsAndFrameRoundTrip) {
  std::mt19937 rng(3);
  const Eigen::Matrix3d x = rot(33, {0.1, 0.7, -0.2});
  const auto pairs = synthetic(x, 5, 0.0, rng);
  const fs::path p = temp_file("pairs_rt.csv", "");
  pmc::recon::write_pairs(p.string(), pairs);
  std::ifstream in(p);
  std::string header;
  std::getline(in, header);
  EXPECT_EQ(header, "sensor_qw,sensor_qx,sensor_qy,sensor_qz,reg_qw,reg_qx,reg_qy,reg_qz");
  const auto back = pmc::recon::read_pairs(p.string());
  ASSERT_EQ(back.size(), pairs.size());
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    EXPECT_LT(back[i].sensor.angularDistance(pairs[i].sensor), 1e-9);
    EXPECT_LT(back[i].reg.angularDistance(pairs[i].reg), 1e-9);
  }
  const auto fit = pmc::recon::fit_frame(back);
  const fs::path f = temp_file("frame_rt.txt", "");
  pmc::recon::write_frame(f.string(), fit);
  EXPECT_FALSE(fs::exists(f.string() + ".partial"));
  EXPECT_LT(angle_between_deg(pmc::recon::read_frame(f.string()).toRotationMatrix(), x), 1e-7);
  std::ifstream fin(f);
  int data_lines = 0, comments = 0;
  for (std::string line; std::getline(fin, line);)
    (line.rfind('#', 0) == 0 ? comments : data_lines)++;
  EXPECT_EQ(data_lines, 1);
  EXPECT_GE(comments, 1 + 5);  // the residual of every pair
}

TEST(FrameFiles, BadPairsAreOneLineErrorsNamingFileRowAndField) {
  const std::string h = "sensor_qw,sensor_qx,sensor_qy,sensor_qz,reg_qw,reg_qx,reg_qy,reg_qz\n";
  const std::string good = "1,0,0,0,0.9659258,0.2588190,0,0\n";
  const auto read = [](const fs::path& p) { return [p] { pmc::recon::read_pairs(p.string()); }; };
  expect_one_line(error_of(read("/nonexistent/pairs.csv")), "/nonexistent/pairs.csv");
  expect_one_line(error_of(read(temp_file("empty.csv", ""))), "empty");
  expect_one_line(error_of(read(temp_file("noheader.csv", good))), "expected sensor_qw,");
  expect_one_line(error_of(read(temp_file("norows.csv", h))), "no rows");
  const std::string m = error_of(read(temp_file("nan.csv", h + good + "1,0,0,0,1,abc,0,0\n")));
  expect_one_line(m, "nan.csv");
  expect_one_line(m, "row 2 field reg_qx='abc'");
  expect_one_line(error_of(read(temp_file("cols.csv", h + "1,0,0,0,1,0,0\n"))),
                  "row 1 has 7 fields, expected 8");
  expect_one_line(error_of(read(temp_file("unit.csv", h + "1,0,0,0,1,0.1,0,0\n"))),
                  "row 1 reg quaternion has norm 1.00499");
  // Within 1e-3 of unit norm is accepted (and normalised).
  EXPECT_EQ(
      pmc::recon::read_pairs(temp_file("near.csv", h + "1.0005,0,0,0,1,0,0,0\n").string()).size(),
      1u);
}

TEST(FrameFiles, BadFrameFilesAreOneLineErrors) {
  const auto read = [](const fs::path& p) { return [p] { pmc::recon::read_frame(p.string()); }; };
  expect_one_line(error_of(read("/nonexistent/frame.txt")), "/nonexistent/frame.txt");
  expect_one_line(error_of(read(temp_file("f_empty.txt", "# only a comment\n"))), "no data line");
  expect_one_line(error_of(read(temp_file("f_three.txt", "1 0 0\n"))), "3 values, expected 4");
  expect_one_line(error_of(read(temp_file("f_nan.txt", "1 0 x 0\n"))), "qy='x'");
  expect_one_line(error_of(read(temp_file("f_unit.txt", "0.5 0 0 0\n"))), "norm 0.5");
  expect_one_line(error_of(read(temp_file("f_two.txt", "1 0 0 0\n1 0 0 0\n"))),
                  "f_two.txt:2: a second data line");
  const Eigen::Quaterniond q =
      pmc::recon::read_frame(temp_file("f_ok.txt", "# x\n\n0 1 0 0\n").string());
  EXPECT_NEAR(q.x(), 1.0, 1e-12);
}
