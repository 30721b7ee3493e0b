// The reference suite's shared conventions: every test prints its measured figure beside its bound.
#include <gtest/gtest.h>

#include "pmc/phantoms/phantom.hpp"

namespace {

TEST(Reference, SuiteBuildsAgainstThePhantomLibrary) {
  EXPECT_FALSE(pmc::phantoms::phantom_names().empty());
}

}  // namespace
