// The three error kinds (pmc/core/error.hpp): their exit codes, the internal kind's message, and
// library throw sites of each kind.
#include <gtest/gtest.h>

#include <cstdlib>
#include <string>

#include "pmc/core/error.hpp"
#include "pmc/phantoms/phantom.hpp"
#include "pmc/phantoms/scanner.hpp"
#include "pmc/recon/compare.hpp"
#include "pmc/seqsim/engine.hpp"
#include "pmc/seqsim/raw_writer.hpp"
#include "pmc/seqsim/scan_plan.hpp"

namespace {

using pmc::ErrorKind;

TEST(ErrorKinds, MapToTheCliExitCodes) {
  EXPECT_EQ(pmc::exit_code(ErrorKind::kBadInput), 2);
  EXPECT_EQ(pmc::exit_code(ErrorKind::kRuntime), 1);
  EXPECT_EQ(pmc::exit_code(ErrorKind::kInternal), 1);
}

TEST(ErrorKinds, EachHelperMakesItsKind) {
  const pmc::Error bad = pmc::bad_input("x: v=3 must be < 2");
  const pmc::Error env = pmc::runtime_failure("x: cannot write f");
  const pmc::Error bug = pmc::internal_error("x: index 9 out of range 0..3");
  EXPECT_EQ(bad.kind(), ErrorKind::kBadInput);
  EXPECT_EQ(env.kind(), ErrorKind::kRuntime);
  EXPECT_EQ(bug.kind(), ErrorKind::kInternal);
  EXPECT_STREQ(bad.what(), "x: v=3 must be < 2");
  EXPECT_STREQ(env.what(), "x: cannot write f");
  EXPECT_STREQ(bug.what(), "internal error: x: index 9 out of range 0..3");
}

template <typename F>
pmc::Error caught(F&& f) {
  try {
    f();
  } catch (const pmc::Error& e) {
    return e;
  }
  ADD_FAILURE() << "no pmc::Error thrown";
  return pmc::runtime_failure("none");
}

// A user's bad value stays bad input; a caller breaking a library's precondition (input no user
// gives) is internal.
TEST(ErrorKinds, LibraryThrowSites) {
  EXPECT_EQ(caught([] { pmc::seqsim::preset_protocol("fig10"); }).kind(), ErrorKind::kBadInput);
  EXPECT_EQ(caught([] { pmc::phantoms::make_phantom("banana"); }).kind(), ErrorKind::kBadInput);

  const auto scanner = pmc::phantoms::ScannerGeometry::defaults(2);
  const pmc::Error coil =
      caught([&] { (void)scanner.coil_sensitivity(2, Eigen::Vector3d::Zero()); });
  EXPECT_EQ(coil.kind(), ErrorKind::kInternal);
  EXPECT_NE(std::string(coil.what()).find("internal error"), std::string::npos) << coil.what();

  const pmc::phantoms::Phantom sphere = pmc::phantoms::make_phantom("sphere");
  EXPECT_EQ(caught([&] {
              pmc::seqsim::simulate_shared({}, sphere, scanner, pmc::seqsim::EngineOptions{});
            }).kind(),
            ErrorKind::kInternal);

  const pmc::seqsim::ScanPlan plan = pmc::seqsim::plan_fixed(pmc::seqsim::preset_protocol("quick"),
                                                             {}, Eigen::Matrix3d::Identity());
  const pmc::seqsim::KSpace short_ks{3, 1, plan.protocol.n_readout(), {}, 0, 3};
  EXPECT_EQ(
      caught([&] { pmc::seqsim::write_ismrmrd("/nonexistent/x.h5", plan, short_ks, {}); }).kind(),
      ErrorKind::kInternal);

  pmc::recon::Image3 img;
  img.n = {4, 4, 4};
  img.data.assign(10, 1.0f);  // not 4·4·4 values: no reader or recon makes such an image
  EXPECT_EQ(caught([&] { (void)pmc::recon::compare_images(img, img); }).kind(),
            ErrorKind::kInternal);
}

}  // namespace
