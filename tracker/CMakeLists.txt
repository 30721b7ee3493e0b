# Boost.Asio tracker server, parser, store, query protocol and client.
file(GLOB PMC_TRACKER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
pmc_add_library(tracker SOURCES ${PMC_TRACKER_SOURCES})
target_link_libraries(pmc_tracker PUBLIC pmc::firmware pmc::core Boost::headers Threads::Threads)
# Boost 1.74's Asio scheduler trips GCC 12's -Wnull-dereference after inlining (a false positive
# inside /usr/include); keep the rest of the warning set.
target_compile_options(pmc_tracker PRIVATE -Wno-null-dereference)
