// libFuzzer target: pmc::recon::read_nifti on arbitrary bytes (plain and gzip: zlib's gzopen
// reads both, whatever the suffix). An accepted image must be self-consistent.
#include <cmath>
#include <cstdlib>

#include "fuzz_util.hpp"
#include "pmc/recon/nifti.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return pmc::fuzz::run_reader(data, size, ".nii", [](const std::string& path) {
    const pmc::recon::Image3 img = pmc::recon::read_nifti(path);
    if (img.n[0] <= 0 || img.n[1] <= 0 || img.n[2] <= 0) std::abort();
    if (img.data.size() != img.size()) std::abort();
    if (!img.spacing_mm.allFinite() || !(img.spacing_mm.minCoeff() > 0)) std::abort();
    if (!img.origin_mm.allFinite() || !img.direction.allFinite()) std::abort();
  });
}
