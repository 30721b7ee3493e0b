// The pmcsim phantom and motion commands, run as a user would.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include "pmc/phantoms/motion.hpp"
#include "pmc/recon/nifti.hpp"

namespace fs = std::filesystem;

namespace {
int run(const std::string& args) {
  const std::string cmd = std::string(PMCSIM_EXE) + " " + args + " >/dev/null 2>&1";
  const int rc = std::system(cmd.c_str());
  return WEXITSTATUS(rc);
}
std::string dir() {
  const auto d = fs::temp_directory_path() / "pmc_cli_phantom_test";
  fs::create_directories(d);
  return d.string();
}
}  // namespace

TEST(CliPhantom, WritesPdAndMapsWithScannerGeometry) {
  const std::string out = dir() + "/pd.nii.gz", prefix = dir() + "/maps";
  fs::remove(out);
  ASSERT_EQ(run("phantom --name pineapple --matrix 64,40,32 --voxel-mm 4,4,4 --maps " + prefix +
                " -o " + out),
            0);
  const auto img = pmc::recon::read_nifti(out);
  EXPECT_EQ(img.n, (std::array<int, 3>{64, 40, 32}));
  EXPECT_LT((img.position_mm(32, 20, 16)).norm(), 1e-4);  // voxel N/2 at the isocentre
  EXPECT_NEAR(img.spacing_mm.x(), 4.0, 1e-6);
  EXPECT_GT(img.at(32 + 8, 20 + 7, 16), 0.5f);  // flesh at (32, 28, 0) mm
  EXPECT_EQ(img.at(2, 2, 2), 0.0f);             // air in the corner
  for (const char* s : {"_labels", "_t1", "_t2star", "_chi"})
    EXPECT_TRUE(fs::exists(prefix + s + ".nii.gz")) << s;
  const auto t1 = pmc::recon::read_nifti(prefix + "_t1.nii.gz");
  EXPECT_NEAR(t1.at(32 + 8, 20 + 7, 16), 800.0f, 1.0f);
  EXPECT_NEAR(t1.at(32 + 8, 20, 16), 900.0f, 1.0f);  // core on the axis
}

TEST(CliPhantom, DefaultsWriteThePineapple) {
  const std::string out = dir() + "/default.nii.gz";
  fs::remove(out);
  ASSERT_EQ(run("phantom -o " + out), 0);
  const auto img = pmc::recon::read_nifti(out);
  EXPECT_EQ(img.n, (std::array<int, 3>{256, 160, 128}));
  double crown = 0;  // the leaves cross the plane x = 95 mm
  for (int k = 0; k < 128; ++k)
    for (int j = 0; j < 160; ++j) crown += double(img.at(128 + 95, j, k));
  EXPECT_GT(crown, 1.0);
}

TEST(CliPhantom, EveryNamedPhantomRuns) {
  for (const char* name : {"sphere", "ellipsoids", "cylinder", "shepp-logan"}) {
    const std::string out = dir() + "/" + name + ".nii";
    EXPECT_EQ(run(std::string("phantom --name ") + name +
                  " --matrix 32,32,32 --voxel-mm 6,6,6 -o " + out),
              0)
        << name;
    EXPECT_TRUE(fs::exists(out)) << name;
  }
}

TEST(CliPhantom, BadInputExitsTwoAndWritesNothing) {
  const std::string out = dir() + "/bad.nii.gz";
  fs::remove(out);
  EXPECT_EQ(run("phantom --name banana -o " + out), 2);
  EXPECT_EQ(run("phantom --matrix 0,10,10 -o " + out), 2);
  EXPECT_EQ(run("phantom --matrix 10,10 -o " + out), 2);
  EXPECT_EQ(run("phantom --voxel-mm 1,-1,1 -o " + out), 2);
  EXPECT_EQ(run("phantom --voxel-mm 1,nan,1 -o " + out), 2);
  EXPECT_EQ(run("phantom --supersample 0 -o " + out), 2);
  EXPECT_EQ(run("phantom -o " + dir() + "/bad.png"), 2);
  EXPECT_EQ(run("phantom --bogus 1 -o " + out), 2);
  EXPECT_FALSE(fs::exists(out));
  EXPECT_EQ(run("phantom --matrix 8,8,8 -o /nonexistent-dir/x.nii.gz"), 2);
  EXPECT_EQ(run("phantom --help"), 0);
}

TEST(CliMotion, ListAndWrite) {
  EXPECT_EQ(run("motion --list"), 0);
  const std::string out = dir() + "/sev.csv";
  fs::remove(out);
  ASSERT_EQ(run("motion fig9-severe --duration-s 20 --seed 4 -o " + out), 0);
  const auto tr = pmc::phantoms::read_motion_csv(out);
  EXPECT_NEAR(tr.samples().back().t_s, 20.0, 1e-9);
  EXPECT_EQ(tr.centre_mm(), pmc::phantoms::scenario_pivot_mm());
  const auto ref = pmc::phantoms::make_scenario("fig9-severe", 20, 4);
  EXPECT_LT(tr.at(11.3).q_scanner_from_object.angularDistance(ref.at(11.3).q_scanner_from_object),
            1e-12);
}

TEST(CliMotion, BadInputExitsTwoAndWritesNothing) {
  const std::string out = dir() + "/badm.csv";
  fs::remove(out);
  EXPECT_EQ(run("motion nope -o " + out), 2);
  EXPECT_EQ(run("motion wobble --duration-s -3 -o " + out), 2);
  EXPECT_EQ(run("motion wobble --duration-s abc -o " + out), 2);
  EXPECT_EQ(run("motion wobble --seed -1 -o " + out), 2);
  EXPECT_EQ(run("motion wobble physio -o " + out), 2);
  EXPECT_FALSE(fs::exists(out));
  EXPECT_EQ(run("motion wobble -o /nonexistent-dir/x.csv"), 2);
}
