// `pmcsim register` and `pmcsim compare` end to end: NIfTI files in, JSON contract and key=value
// lines out, exit codes for bad usage.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <numbers>
#include <sstream>

#include <sys/wait.h>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "pmc/recon/nifti.hpp"
#include "pmc/recon/register.hpp"
#include "recon_test_util.hpp"

namespace {

using pmc::recon::Image3;

// Three ellipsoids (no symmetry), 4×4×8 sub-samples per voxel (0.5 mm), in the object moved by R,
// t.
Image3 blobs(const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
  Image3 img;
  img.n = {64, 56, 28};
  img.spacing_mm = {2.0, 2.0, 4.0};
  for (int d = 0; d < 3; ++d) img.origin_mm[d] = -(img.n[d] / 2) * img.spacing_mm[d];
  img.data.assign(img.size(), 0.0f);
  const Eigen::Vector3d c[3] = {{0, 0, 0}, {25, 15, 10}, {-20, -10, 20}};
  const Eigen::Vector3d s[3] = {{45, 30, 28}, {10, 8, 8}, {8, 12, 6}};
  const float v[3] = {1.0f, 1.8f, 0.4f};
  for (int k = 0; k < img.n[2]; ++k)
    for (int j = 0; j < img.n[1]; ++j)
      for (int i = 0; i < img.n[0]; ++i) {
        double acc = 0;
        for (int sub = 0; sub < 128; ++sub) {
          const Eigen::Vector3d y =
              img.position_mm(i + (sub % 4 + 0.5) / 4 - 0.5, j + ((sub / 4) % 4 + 0.5) / 4 - 0.5,
                              k + (sub / 16 + 0.5) / 8 - 0.5);
          const Eigen::Vector3d x = R.transpose() * (y - t);
          float val = 0;
          for (int b = 0; b < 3; ++b)
            if (((x - c[b]).array() / s[b].array()).matrix().squaredNorm() <= 1) val = v[b];
          acc += static_cast<double>(val);
        }
        img.at(i, j, k) = static_cast<float>(acc / 128);
      }
  return img;
}

int run(const std::string& args, std::string* out = nullptr) {
  const std::string cmd = std::string(PMCSIM_EXE) + " " + args + " 2>&1";
  FILE* pipe = popen(cmd.c_str(), "r");
  std::string text;
  char buf[512];
  while (pipe && fgets(buf, sizeof buf, pipe)) text += buf;
  const int status = pipe ? pclose(pipe) : -1;
  if (out) *out = text;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST(RegisterCli, JsonContractAndCompareOfTheResampledImage) {
  pmc::test::TempDir dir;
  const Eigen::Vector3d axis = Eigen::Vector3d(0.6, 0.7, 0.39).normalized();
  const Eigen::Matrix3d R = Eigen::AngleAxisd(12 * std::numbers::pi / 180, axis).toRotationMatrix();
  const Eigen::Vector3d t(2.0, -1.5, 1.0);
  pmc::recon::write_nifti(blobs(Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero()),
                          dir.file("fixed.nii.gz"));
  pmc::recon::write_nifti(blobs(R, t), dir.file("moving.nii.gz"));
  ASSERT_EQ(run("register " + dir.file("fixed.nii.gz") + " " + dir.file("moving.nii.gz") +
                " --json " + dir.file("t.json") + " -o " + dir.file("back.nii.gz")),
            0);
  std::ifstream in(dir.file("t.json"));
  const auto j = nlohmann::json::parse(in);
  // The file contract is checked here; accuracy at the real voxels is register_test's job, so the
  // coarse 2×2×4 mm grid gets 0.2°.
  EXPECT_NEAR(j.at("angle_deg").get<double>(), 12.0, 0.2);
  const Eigen::Vector3d reg_axis(j["axis"][0].get<double>(), j["axis"][1].get<double>(),
                                 j["axis"][2].get<double>());
  EXPECT_NEAR(reg_axis.norm(), 1.0, 1e-9);
  EXPECT_LT(std::acos(std::min(1.0, reg_axis.dot(axis))) * 180 / std::numbers::pi, 1.0);
  EXPECT_GE(j["quaternion"][0].get<double>(), 0.0);
  EXPECT_NEAR(j["quaternion"][0].get<double>(), std::cos(6 * std::numbers::pi / 180), 2e-4);
  for (int d = 0; d < 3; ++d) EXPECT_NEAR(j["translation_mm"][d].get<double>(), t[d], 0.2);
  EXPECT_FALSE(std::ifstream(dir.file("t.json.partial")).good());

  // --flatten (intensity flattening before the metric) on the same pair: same contract and
  // accuracy.
  ASSERT_EQ(run("register " + dir.file("fixed.nii.gz") + " " + dir.file("moving.nii.gz") +
                " --flatten --json " + dir.file("flat.json")),
            0);
  std::ifstream flat_in(dir.file("flat.json"));
  EXPECT_NEAR(nlohmann::json::parse(flat_in).at("angle_deg").get<double>(), 12.0, 0.2);
  std::string bad;
  EXPECT_EQ(run("register " + dir.file("fixed.nii.gz") + " " + dir.file("moving.nii.gz") +
                    " --flatten --flatten-sigma-voxels 0",
                &bad),
            2);
  EXPECT_NE(bad.find("flatten_sigma_voxels"), std::string::npos) << bad;

  std::string text;
  ASSERT_EQ(run("compare " + dir.file("back.nii.gz") + " " + dir.file("fixed.nii.gz"), &text), 0);
  std::istringstream lines(text);
  std::map<std::string, double> kv;
  for (std::string line; std::getline(lines, line);)
    if (auto eq = line.find('='); eq != std::string::npos)
      kv[line.substr(0, eq)] = std::stod(line.substr(eq + 1));
  for (const char* key :
       {"nrmse", "ssim", "edge_strength", "edge_strength_ref", "mask_voxels", "ref_max"})
    EXPECT_EQ(kv.count(key), 1u) << key << " missing in:\n" << text;
  EXPECT_LT(kv["nrmse"], 0.1);
  EXPECT_GT(kv["ssim"], 0.9);
}

TEST(RegisterCli, BadUsageExitsTwoWithAMessage) {
  std::string text;
  EXPECT_EQ(run("register only_one.nii.gz", &text), 2);
  EXPECT_NE(text.find("FIXED and MOVING"), std::string::npos) << text;
  EXPECT_EQ(run("register a.nii.gz b.nii.gz --mode affine", &text), 2);
  EXPECT_NE(text.find("affine"), std::string::npos) << text;
  EXPECT_EQ(run("compare /nonexistent/a.nii.gz /nonexistent/b.nii.gz", &text), 2);
}

}  // namespace
