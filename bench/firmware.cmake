# Firmware and device benchmarks. Run: build/release/bench/bench_firmware (never in CI).
#   ns per filter update, encode cost, emulator speed vs real time (60 s scenario, file output),
#   packet rate through a pty read with termios at 460800 baud.
# Instructions per update (deterministic): bench_firmware_callgrind N runs N updates;
#   valgrind --tool=callgrind for N=1000 and N=11000, difference / 10000 (bench/firmware_callgrind.sh).
pmc_add_bench(bench_firmware SOURCES ${CMAKE_CURRENT_LIST_DIR}/bench_firmware.cpp LIBS pmc::board pmc::firmware)
# The firmware sources compiled again for plain x86-64 (no AVX-512: valgrind cannot run it, and a
# microcontroller has no SIMD either), -O3, no exceptions/RTTI as on the device.
file(GLOB PMC_FIRMWARE_CG_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/firmware/src/*.cpp)
add_executable(bench_firmware_callgrind ${CMAKE_CURRENT_LIST_DIR}/bench_firmware_callgrind.cpp ${PMC_FIRMWARE_CG_SOURCES})
target_include_directories(bench_firmware_callgrind PRIVATE ${PROJECT_SOURCE_DIR}/firmware/include)
pmc_set_warnings(bench_firmware_callgrind)
target_compile_options(bench_firmware_callgrind PRIVATE -O3 -march=x86-64 -fno-exceptions -fno-rtti)
