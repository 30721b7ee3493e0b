// Force-included into every test TU (tests/CMakeLists.txt). The paths of the pmcsim binary, the
// source tree and the build tree come from the environment, not from -D definitions: absolute
// paths baked into the compile line differ between clones, so ccache would miss every test TU in
// a fresh clone (CCACHE_BASEDIR rewrites path options, not -D values). ctest sets the variables
// (tests/CMakeLists.txt, pmc_test_env.cmake); a test binary run by hand needs them exported.
#pragma once

#include <cstdio>
#include <cstdlib>

namespace pmc::test {

// The value of environment variable `name`; exits the test binary with one clear line when unset.
inline const char* pmc_test_path(const char* name) {
  const char* value = std::getenv(name);
  if (value == nullptr || *value == '\0') {
    std::fprintf(stderr,
                 "%s is not set: run the tests through ctest (it sets PMCSIM_EXE, PMC_SOURCE_DIR, "
                 "PMC_BINARY_DIR), or export it by hand (see tests/pmc_test_paths.hpp)\n",
                 name);
    std::exit(2);
  }
  return value;
}

}  // namespace pmc::test

// The names the suites use (each a const char*).
#define PMCSIM_EXE (::pmc::test::pmc_test_path("PMCSIM_EXE"))
#define PMC_SOURCE_DIR (::pmc::test::pmc_test_path("PMC_SOURCE_DIR"))
#define PMC_BINARY_DIR (::pmc::test::pmc_test_path("PMC_BINARY_DIR"))
