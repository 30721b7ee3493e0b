# One place that sets warnings, the instruction-set level (PmcArch.cmake) and sanitizers for every
# pmcsim target.
function(pmc_set_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow
    -Wnon-virtual-dtor -Wcast-align -Woverloaded-virtual -Wnull-dereference
    -Wdouble-promotion -Wformat=2 -Wimplicit-fallthrough)
  if(PMC_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
  target_compile_options(${target} PRIVATE ${PMC_ARCH_FLAGS})
  if(PMC_SANITIZE)
    target_compile_options(${target} PRIVATE -fsanitize=${PMC_SANITIZE} -fno-omit-frame-pointer
      -fno-sanitize-recover=all)
    # ISMRMRD's Acquisition accessors (scan_counter(), idx(), ...) return references into its
    # #pragma pack(2) header, so every caller reads and writes misaligned uint32/float fields: UB
    # by the letter, harmless on x86-64, and unavoidable through that API. (docs/RELIABILITY.md)
    if(PMC_SANITIZE MATCHES "undefined")
      target_compile_options(${target} PRIVATE -fno-sanitize=alignment)
    endif()
    target_link_options(${target} PRIVATE -fsanitize=${PMC_SANITIZE})
  endif()
endfunction()

# Library helper: pmc_add_library(name SOURCES ...) -> pmc_<name> + alias pmc::<name>.
function(pmc_add_library name)
  cmake_parse_arguments(A "" "" "SOURCES" ${ARGN})
  add_library(pmc_${name} STATIC ${A_SOURCES})
  add_library(pmc::${name} ALIAS pmc_${name})
  target_include_directories(pmc_${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
    PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
  pmc_set_warnings(pmc_${name})
endfunction()
