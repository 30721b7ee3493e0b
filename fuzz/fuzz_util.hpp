#pragma once
// Shared by the file-reading fuzz targets: the readers take a path, so each input is written to
// one temp file per process (rewritten every run) rather than adding string overloads to the
// libraries. Anything but pmc::Error escaping a reader is a finding: it aborts, and libFuzzer
// saves the input.
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>

#include "pmc/core/error.hpp"

namespace pmc::fuzz {

// The temp path lives in $TMPDIR (or /tmp) and carries the pid, so parallel fuzz jobs
// (-jobs=N) never share a file.
inline std::string temp_path(const char* suffix) {
  const char* dir = std::getenv("TMPDIR");
  return std::string(dir && *dir ? dir : "/tmp") + "/pmc_fuzz_" + std::to_string(::getpid()) +
         suffix;
}

inline bool write_file(const std::string& path, const uint8_t* data, size_t size) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) return false;
  const bool ok = std::fwrite(data, 1, size, f) == size;
  return std::fclose(f) == 0 && ok;
}

// Runs read(path) on the input; a pmc::Error of bad input or a runtime failure is the expected
// outcome for bad bytes (an internal error is a bug whatever the input).
template <typename Read>
int run_reader(const uint8_t* data, size_t size, const char* suffix, Read&& read) {
  static const std::string path = temp_path(suffix);
  if (!write_file(path, data, size)) {
    std::fprintf(stderr, "fuzz: cannot write %s\n", path.c_str());
    std::abort();
  }
  try {
    read(path);
  } catch (const pmc::Error& e) {
    if (std::string(e.what()).empty()) std::abort();  // an error must say what is wrong
    if (e.kind() == pmc::ErrorKind::kInternal) {
      std::fprintf(stderr, "fuzz: %s\n", e.what());
      std::abort();
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz: non-pmc exception escaped the reader: %s\n", e.what());
    std::abort();
  }
  return 0;
}

}  // namespace pmc::fuzz
