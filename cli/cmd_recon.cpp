// pmcsim recon: ISMRMRD raw k-space -> sum-of-squares magnitude NIfTI (scanner-frame mm).
#include <iostream>

#include "command.hpp"
#include "pmc/core/error.hpp"
#include "pmc/recon/kspace.hpp"
#include "pmc/recon/nifti.hpp"
#include "pmc/recon/panels.hpp"
#include "pmc/recon/reconstruct.hpp"

namespace {

constexpr const char* kUsage =
    "usage: pmcsim recon RAW.h5 -o IMG.nii.gz [--png MONTAGE.png]\n"
    "  Reads ISMRMRD k-space (docs/CONVENTIONS.md layout), inverse 3D FFT per coil, removes the "
    "2x\n"
    "  readout oversampling, combines coils by sum of squares and writes a float32 NIfTI whose\n"
    "  world is the scanner frame in mm. --png adds a montage of the orthogonal mid-slices\n"
    "  (window 0..max). Exit 0 ok, 2 bad usage or input, 1 runtime failure.";

std::string default_output(const std::string& raw) {
  const auto dot = raw.rfind(".h5");
  return (dot != std::string::npos && dot + 3 == raw.size() ? raw.substr(0, dot) : raw) + ".nii.gz";
}

int run_recon(pmc::cli::Args& args) {
  const auto& pos = args.positionals();
  if (pos.size() != 1)
    throw pmc::bad_input("recon: expected exactly one RAW.h5 argument, got " +
                         std::to_string(pos.size()) + " (see pmcsim recon --help)");
  const std::string out = args.get_or("-o", default_output(pos[0]));
  const auto png = args.get("--png");
  args.finish();
  const pmc::recon::KSpace ks = pmc::recon::read_ismrmrd(pos[0]);
  const auto cov = pmc::recon::coverage(ks);
  if (cov.missing > 0 || cov.duplicates > 0)
    std::cerr << "pmcsim recon: note: " << cov.missing << " k-space lines missing (zero-filled), "
              << cov.duplicates << " acquired more than once (last kept)\n";
  const pmc::recon::Image3 img = pmc::recon::reconstruct_sos(ks);
  pmc::recon::write_nifti(img, out);
  if (png) pmc::recon::write_montage_png(img, *png);
  return 0;
}

}  // namespace

PMC_REGISTER_COMMAND("recon", "reconstruct ISMRMRD k-space to a NIfTI magnitude image", kUsage, {},
                     run_recon);
