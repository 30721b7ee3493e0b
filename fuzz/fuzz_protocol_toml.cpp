// libFuzzer target: pmc::seqsim::load_protocol_toml on arbitrary bytes (toml++ parses them). A
// protocol it accepts must pass its own validation and give a finite, positive scan geometry.
#include <cmath>
#include <cstdlib>

#include "fuzz_util.hpp"
#include "pmc/seqsim/protocol.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return pmc::fuzz::run_reader(data, size, ".toml", [](const std::string& path) {
    const pmc::seqsim::Protocol p = pmc::seqsim::load_protocol_toml(path);
    try {
      p.validate("fuzz");
    } catch (const pmc::Error&) {
      std::abort();  // the loader returned a protocol it should have rejected
    }
    if (!(p.n_readout() > 0 && p.n_lines() > 0)) std::abort();
    if (!p.fov_mm().allFinite() || !(p.fov_mm().minCoeff() > 0)) std::abort();
    if (!std::isfinite(p.dwell_s()) || !(p.dwell_s() > 0)) std::abort();
  });
}
