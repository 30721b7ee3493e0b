// libFuzzer target: pmc::recon::read_ismrmrd on arbitrary bytes. HDF5 and ISMRMRD are not
// instrumented (Debian builds), so coverage guidance stops at their API; the target still checks
// that every malformed file becomes a pmc::Error and that accepted k-space is self-consistent.
#include <cstdlib>

#include "fuzz_util.hpp"
#include "pmc/recon/kspace.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return pmc::fuzz::run_reader(data, size, ".h5", [](const std::string& path) {
    const pmc::recon::KSpace ks = pmc::recon::read_ismrmrd(path);
    try {
      pmc::recon::validate_kspace(ks, "fuzz");
    } catch (const pmc::Error&) {
      std::abort();  // the reader returned k-space it should have rejected
    }
  });
}
