// The effect units (seqsim/src/effect_units.hpp): the words, defaults and dependences of
// `Effects` come from them, and VoxelPhysics combines their hooks as products of factors computed
// here from the scanner's fields and the signal equation.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "direct_util.hpp"
#include "effect_units.hpp"
#include "pmc/core/error.hpp"
#include "pmc/phantoms/phantom.hpp"
#include "pmc/phantoms/scanner.hpp"
#include "pmc/seqsim/fine_object.hpp"

using namespace pmc;
using namespace pmc::seqsim;

namespace {
int flags_on(const Effects& e) {
  int n = 0;
  detail::for_each_unit([&](auto u) { n += (e.*decltype(u)::flag) ? 1 : 0; });
  return n;
}
}  // namespace

TEST(EffectUnits, WordsAndDefaultsComeFromTheUnits) {
  // The --effects contract: these words, in this order.
  EXPECT_EQ(Effects::names(), "coils,b0,b1,slab,noise,t2star,gradnl,spinhistory");
  EXPECT_EQ(Effects::parse(Effects::names()).str(), Effects::names());
  EXPECT_EQ(flags_on(Effects::parse(Effects::names())), 8);
  detail::for_each_unit([&](auto u) {
    using U = decltype(u);
    const Effects one = Effects::parse(U::name);
    EXPECT_EQ(one.str(), U::name);
    EXPECT_EQ(flags_on(one), 1) << U::name;
    EXPECT_TRUE(one.*U::flag) << U::name;
    EXPECT_EQ(Effects::all().*U::flag, U::in_all) << U::name;
  });
  EXPECT_EQ(Effects::all().str(), "coils,b0,b1,slab,noise,t2star,spinhistory");
  EXPECT_EQ(Effects::parse("all,gradnl").str(), Effects::names());
  EXPECT_EQ(Effects::parse("gradnl,all").str(), Effects::names());
  EXPECT_EQ(Effects::parse("none").str(), "none");
  try {
    Effects::parse("b0,shim");
    FAIL() << "an unknown word was accepted";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("'shim'"), std::string::npos) << what;
    EXPECT_NE(what.find(Effects::names()), std::string::npos) << what;
  }
}

TEST(EffectUnits, DependsIsTheUnionOfTheDeclarations) {
  EXPECT_EQ(Effects::none().depends(), 0u);
  EXPECT_EQ(Effects::parse("noise").depends(), 0u);
  EXPECT_EQ(Effects::parse("coils").depends(), unsigned(kDependsPose));
  EXPECT_EQ(Effects::parse("b0").depends(), unsigned(kDependsPose | kDependsReadoutTime));
  EXPECT_EQ(Effects::parse("t2star").depends(), unsigned(kDependsReadoutTime));
  EXPECT_EQ(Effects::parse("slab").depends(), unsigned(kDependsPose | kDependsGradientFrame));
  EXPECT_EQ(Effects::parse("spinhistory").depends(), unsigned(kDependsHistory));
  EXPECT_EQ(Effects::parse("coils,t2star").depends(), unsigned(kDependsPose | kDependsReadoutTime));
  EXPECT_FALSE(Effects::parse("noise,t2star").pose_dependent());
  EXPECT_EQ(Effects::all().depends(),
            unsigned(kDependsPose | kDependsReadoutTime | kDependsHistory | kDependsGradientFrame));
}

TEST(EffectUnits, FlipAndSteadyFactorsAreProductsOfEachUnits) {
  const phantoms::Phantom ph = phantoms::make_phantom("ellipsoids");
  ASSERT_GE(ph.tissues.size(), 2u);
  const auto scanner = phantoms::ScannerGeometry::defaults(2);
  Protocol p = seqsim_test::tiny();
  p.slab_mm = 20;  // its edges cross the 32 mm object
  p.slab_edge_mm = 6;
  FineObject obj;
  obj.grid = phantoms::Grid3::centred({8, 8, 8}, Eigen::Vector3d(4, 4, 4));
  for (size_t v = 0; v < obj.grid.size(); ++v) {
    obj.m0.push_back(1.0f + 0.1f * float(v % 5));
    obj.label.push_back(std::uint16_t(1));
    obj.active.push_back(std::uint32_t(v));
  }
  const Eigen::Vector3d centre(3, -2, 5);
  auto physics = [&](const char* effects) {
    return VoxelPhysics(obj, ph, scanner, p, Effects::parse(effects), 1, centre);
  };
  const VoxelPhysics b1 = physics("b1"), slab = physics("slab"), both = physics("b1,slab"),
                     history = physics("b1,slab,spinhistory");
  const phantoms::Pose pose{
      Eigen::Quaterniond(Eigen::AngleAxisd(0.2, Eigen::Vector3d(1, 2, 0).normalized())),
      Eigen::Vector3d(1, -3, 4)};
  const Eigen::Matrix3d G =
      Eigen::AngleAxisd(0.3, Eigen::Vector3d(0, 1, 1).normalized()).toRotationMatrix();
  const PoseFrame f = both.frame(pose, G);
  const Eigen::Matrix3d A = pose.q_scanner_from_object.toRotationMatrix();
  const double alpha = p.flip_deg * M_PI / 180;
  const double e1 = std::exp(-p.tr_ms / ph.tissues[1].t1_ms);
  auto ernst = [&](double a) { return std::sin(a) * (1 - e1) / (1 - std::cos(a) * e1); };
  const Eigen::Vector3d n = G.col(2), n_o = A.transpose() * n;
  const double half = 0.5 * (n_o.cwiseAbs().dot(obj.grid.spacing_mm));
  int partial = 0;
  VoxelTerms t;
  for (std::uint32_t v = 0; v < std::uint32_t(obj.grid.size()); ++v) {
    const int i = int(v % 8), j = int((v / 8) % 8), k = int(v / 64);
    const Eigen::Vector3d x_s = A * (obj.grid.position_mm(i, j, k) - centre) + centre + pose.d_mm;
    const double b = scanner.b1_scale(x_s);
    const double s = slab_fraction(n.dot(x_s), half, p.slab_mm, p.slab_edge_mm);
    if (s > 0 && s < 1) ++partial;
    const double m0 = double(obj.m0[v]);
    EXPECT_NEAR(b1.flip_scale(v, f), b, 1e-12);
    EXPECT_NEAR(slab.flip_scale(v, f), s, 1e-12);
    EXPECT_NEAR(both.flip_scale(v, f), b * s, 1e-12);
    EXPECT_NEAR(b1.steady_amp(v, f), m0 * ernst(alpha * b) / ernst(alpha), 1e-12);
    EXPECT_NEAR(both.steady_amp(v, f), m0 * ernst(alpha * b) / ernst(alpha) * s, 1e-12);
    both.terms(v, f, 0, 1, t);
    EXPECT_NEAR(double(t.amp), both.steady_amp(v, f), 1e-6 * m0);
    // With spin history the flips act through the history: the weight's amplitude is m0.
    history.terms(v, f, 0, 1, t);
    EXPECT_EQ(double(t.amp), m0);
    EXPECT_NEAR(history.flip_scale(v, f), b * s, 1e-12);
  }
  EXPECT_GT(partial, 20);  // the slab's transition crosses the object
}
