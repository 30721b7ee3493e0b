# Portable device firmware: heap-free, exception-free, float. Depends on nothing.
file(GLOB PMC_FIRMWARE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
pmc_add_library(firmware SOURCES ${PMC_FIRMWARE_SOURCES})
target_compile_options(pmc_firmware PRIVATE -fno-exceptions -fno-rtti)
target_compile_features(pmc_firmware PUBLIC cxx_std_17)
