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
    ${PROJECT_SOURCE_DIR}/tracker/include ${PROJECT_SOURCE_DIR}/phantoms/include)
  target_compile_options(${target} PRIVATE -g -O1 -fsanitize=fuzzer,address,undefined
    -fno-sanitize-recover=all)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer,address,undefined)
  if(PMC_BUILD_TESTS)
    # A short bounded run (also what CI runs when the fuzz build is enabled).
    add_test(NAME ${target}.bounded COMMAND ${target} -runs=300000 -max_total_time=30 -max_len=4096)
    set_tests_properties(${target}.bounded PROPERTIES LABELS fuzz TIMEOUT 120)
  endif()
endforeach()
