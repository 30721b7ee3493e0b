# The instruction-set level every pmcsim target is compiled for (PMC_ARCH, docs/engine.md,
# "Instruction-set level"). The default is a fixed level, x86-64-v2 (SSE4.2, SSSE3, POPCNT: Intel
# Nehalem, AMD Bulldozer and later), so a build runs the same code on every machine (FFTW and
# glibc's libm still pick their SIMD code at run time); "native" tunes for the build machine
# (-march=native), any other value is passed to -march as it is (x86-64, x86-64-v3, znver4, ...),
# and an empty value leaves the compiler's default. The compiler never fuses a multiply and an add
# (-ffp-contract=off) and pmcsim's own code spells out its operations, so the level changes their
# instructions, not their rounding. Eigen's kernels, though, call fused multiply-adds wherever the
# level has FMA (x86-64-v3, and native on most CPUs of the last decade; Eigen refuses AVX-512
# without FMA, so -mno-fma is no way out): such a build rounds some Eigen products differently.
# Every target that includes Eigen must use the same level: Eigen's alignment, and so the layout of
# every struct holding a fixed-size Eigen type, depends on it (pmc_set_warnings applies it).
set(PMC_ARCH "x86-64-v2" CACHE STRING
  "Instruction-set level: x86-64-v2 (default), native (-march=native), another -march value, or empty")

# PMC_NATIVE (ON by default until it was replaced by PMC_ARCH) is removed from the cache: an old
# build directory holds PMC_NATIVE=ON without anyone having asked for it.
if(DEFINED PMC_NATIVE)
  message(WARNING "PMC_NATIVE is no longer used and was removed from the cache; the level is "
    "PMC_ARCH=${PMC_ARCH} (for the build machine's CPU: -DPMC_ARCH=native)")
  unset(PMC_NATIVE CACHE)
endif()

set(PMC_ARCH_FLAGS -ffp-contract=off)
if(NOT PMC_ARCH STREQUAL "")
  include(CheckCXXCompilerFlag)
  string(MAKE_C_IDENTIFIER "PMC_MARCH_${PMC_ARCH}" pmc_arch_check)
  check_cxx_compiler_flag("-march=${PMC_ARCH}" ${pmc_arch_check})
  if(NOT ${pmc_arch_check})
    message(FATAL_ERROR "PMC_ARCH=${PMC_ARCH}: ${CMAKE_CXX_COMPILER_ID} "
      "${CMAKE_CXX_COMPILER_VERSION} does not accept -march=${PMC_ARCH}; expected x86-64-v2, "
      "native, another -march value of this compiler, or empty")
  endif()
  list(APPEND PMC_ARCH_FLAGS -march=${PMC_ARCH})
endif()
message(STATUS "pmcsim instruction-set level: PMC_ARCH=${PMC_ARCH} (${PMC_ARCH_FLAGS})")
