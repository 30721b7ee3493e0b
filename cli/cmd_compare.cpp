// pmcsim compare: NRMSE, SSIM and edge strength of an image against a reference on the same grid.
#include <iostream>

#include "command.hpp"
#include "pmc/core/error.hpp"
#include "pmc/recon/compare.hpp"
#include "pmc/recon/nifti.hpp"

namespace {

constexpr const char* kUsage =
    "usage: pmcsim compare A REF [--diff DIFF.nii.gz]\n"
    "  Compares A with REF (same voxel grid; register first otherwise) inside REF's object mask\n"
    "  (REF > 10 % of its maximum) and prints one key=value per line: nrmse (||A-REF||/||REF||),\n"
    "  ssim (3D, Gaussian sigma 1.5 voxels, K1 0.01, K2 0.03, L = max REF), edge_strength and\n"
    "  edge_strength_ref (mean gradient magnitude per mm), mask_voxels, ref_max. --diff writes\n"
    "  |A-REF| in the mask scaled to 0..25 % of max REF (1 = 25 %, as Fig 8).\n"
    "  Exit 0 ok, 2 bad usage or input, 1 runtime failure.";

int run_compare(pmc::cli::Args& args) {
  const auto& pos = args.positionals();
  if (pos.size() != 2)
    throw pmc::bad_input("compare: expected A and REF, got " + std::to_string(pos.size()) +
                         " arguments (see pmcsim compare --help)");
  const auto diff = args.get("--diff");
  args.finish();
  const pmc::recon::Image3 a = pmc::recon::read_nifti(pos[0]);
  const pmc::recon::Image3 ref = pmc::recon::read_nifti(pos[1]);
  const auto m = pmc::recon::compare_images(a, ref);
  std::cout.precision(8);
  std::cout << "nrmse=" << m.nrmse << "\nssim=" << m.ssim << "\nedge_strength=" << m.edge_strength
            << "\nedge_strength_ref=" << m.edge_strength_ref << "\nmask_voxels=" << m.mask_voxels
            << "\nref_max=" << m.ref_max << "\n";
  if (diff) pmc::recon::write_nifti(pmc::recon::difference_display(a, ref), *diff);
  return 0;
}

}  // namespace

PMC_REGISTER_COMMAND("compare", "NRMSE, SSIM and edge strength against a reference image", kUsage,
                     {}, run_compare);
