# libFuzzer targets. clang only, in a build directory of their own:
#   CC=clang CXX=clang++ cmake -S . -B build/fuzz -G Ninja -DPMC_BUILD_FUZZ=ON -DPMC_BUILD_TESTS=OFF \
#     -DPMC_BUILD_BENCH=OFF && cmake --build build/fuzz --target fuzzers
# scripts/ci-fuzz.sh does exactly that and runs each target briefly on fuzz/corpus/<target>/.
#
# pmc_add_fuzzer(NAME SOURCES ... LIBS ...): one libFuzzer binary in build/<dir>/fuzz/NAME.
# Every pmc_* library it links is compiled with coverage instrumentation (fuzzer-no-link) and the
# same sanitizers, so the fuzzer sees inside our code; third-party libraries stay uninstrumented.
if(PMC_SANITIZE)
  message(FATAL_ERROR "PMC_BUILD_FUZZ sets its own sanitizers: leave PMC_SANITIZE empty")
endif()

set(PMC_FUZZ_SANITIZE "address,undefined" CACHE STRING "Sanitizers for the fuzz build")
set(PMC_FUZZ_COMPILE -fsanitize=fuzzer-no-link,${PMC_FUZZ_SANITIZE} -fno-sanitize-recover=undefined
  -fno-omit-frame-pointer -g)
set_property(GLOBAL PROPERTY PMC_FUZZ_INSTRUMENTED "")
add_custom_target(fuzzers)

function(pmc_fuzz_instrument lib)
  get_property(done GLOBAL PROPERTY PMC_FUZZ_INSTRUMENTED)
  if(NOT lib IN_LIST done AND TARGET ${lib})
    get_target_property(type ${lib} TYPE)
    if(type STREQUAL "STATIC_LIBRARY")
      target_compile_options(${lib} PRIVATE ${PMC_FUZZ_COMPILE})
    endif()
    set_property(GLOBAL APPEND PROPERTY PMC_FUZZ_INSTRUMENTED ${lib})
  endif()
endfunction()

function(pmc_add_fuzzer name)
  cmake_parse_arguments(A "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${A_SOURCES})
  target_link_libraries(${name} PRIVATE ${A_LIBS})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  # Same flags as the libraries, the instruction-set level included (PMC_ARCH): Eigen's alignment
  # (and so the layout of every struct holding a fixed-size Eigen type) depends on it, and a
  # mismatch corrupts memory.
  pmc_set_warnings(${name})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer,${PMC_FUZZ_SANITIZE}
    -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,${PMC_FUZZ_SANITIZE})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
  # Instrument the pmc libraries this target links, and theirs (one level is enough here:
  # every pmc library's own pmc dependencies are listed by the fuzz target too when needed).
  foreach(lib ${A_LIBS})
    string(REPLACE "pmc::" "pmc_" real ${lib})
    pmc_fuzz_instrument(${real})
    if(TARGET ${real})
      get_target_property(deps ${real} LINK_LIBRARIES)
      foreach(dep ${deps})
        string(REPLACE "pmc::" "pmc_" dep_real "${dep}")
        if(dep_real MATCHES "^pmc_")
          pmc_fuzz_instrument(${dep_real})
        endif()
      endforeach()
    endif()
  endforeach()
  add_dependencies(fuzzers ${name})
endfunction()

# ---- tracker parser / request decoder targets ----
# libFuzzer targets (clang only; top-level adds this folder when PMC_BUILD_FUZZ=ON):
#   cmake -S . -B build/fuzz -G Ninja -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang \
#     -DPMC_BUILD_FUZZ=ON -DPMC_BUILD_BENCH=OFF && cmake --build build/fuzz --target fuzz_parser fuzz_request
#   build/fuzz/fuzz/fuzz_parser -max_total_time=60
# The sources under test are compiled into each target so that they carry coverage instrumentation.
set(PMC_FUZZ_SOURCES
  ${PROJECT_SOURCE_DIR}/firmware/src/packet.cpp
  ${PROJECT_SOURCE_DIR}/tracker/src/parser.cpp
  ${PROJECT_SOURCE_DIR}/tracker/src/store.cpp
  ${PROJECT_SOURCE_DIR}/tracker/src/protocol.cpp)
foreach(target fuzz_parser fuzz_request)
  add_executable(${target} ${target}.cpp ${PMC_FUZZ_SOURCES})
  target_include_directories(${target} PRIVATE ${PROJECT_SOURCE_DIR}/firmware/include
    ${PROJECT_SOURCE_DIR}/tracker/include ${PROJECT_SOURCE_DIR}/phantoms/include
    ${PROJECT_SOURCE_DIR}/core/include)
  target_compile_options(${target} PRIVATE -g -O1 -fsanitize=fuzzer,address,undefined
    -fno-sanitize-recover=all)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer,address,undefined)
endforeach()

if(TARGET fuzz_parser)
  add_dependencies(fuzzers fuzz_parser fuzz_request)
endif()

# Every fuzz_*.cmake beside this file adds its targets (one file per area, so a new target never
# edits another area's lines).
file(GLOB PMC_FUZZ_CMAKE CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cmake)
foreach(f ${PMC_FUZZ_CMAKE})
  include(${f})
endforeach()
