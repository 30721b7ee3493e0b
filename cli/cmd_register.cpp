// pmcsim register: rigid or translation-only registration of two NIfTI images (scanner frame).
#include <iostream>

#include "command.hpp"
#include "pmc/core/error.hpp"
#include "pmc/recon/nifti.hpp"
#include "pmc/recon/register.hpp"

namespace {

constexpr const char* kUsage =
    "usage: pmcsim register FIXED MOVING [--mode rigid|translation] [--metric meansquares|mattes]\n"
    "                       [--robust] [--flatten [--flatten-sigma-voxels X]] [-o OUT.nii.gz]\n"
    "                       [--json T.json]\n"
    "  Finds the object's motion from FIXED to MOVING, x_moving = R*x_fixed + t in scanner mm\n"
    "  (ITK v4 versor rigid or translation, moments initialisation, shrink 4/2/1, smoothing 2/1/0\n"
    "  voxels, voxels near the object only; --robust re-runs the levels without residual "
    "outliers).\n"
    "  --flatten divides both images by their own masked local mean (Gaussian sigma = X times the\n"
    "  largest voxel spacing, default X = 3) before registering: removes coil/B1 shading that "
    "stays\n"
    "  in the scanner frame and pulls plain mean squares towards zero motion; what `pmcsim "
    "reproduce`\n"
    "  uses for Table I.\n"
    "  Prints angle_deg, axis, quaternion (w first, w >= 0) and translation_mm; --json writes "
    "them\n"
    "  (docs/registration.md);\n"
    "  -o writes MOVING resampled onto FIXED's grid. Exit 0 ok, 2 bad usage or input, 1 runtime "
    "failure.";

pmc::recon::RegistrationSettings settings_from(pmc::cli::Args& args) {
  pmc::recon::RegistrationSettings s;
  const std::string mode = args.get_or("--mode", "rigid");
  if (mode == "rigid")
    s.mode = pmc::recon::RegistrationMode::kRigid;
  else if (mode == "translation")
    s.mode = pmc::recon::RegistrationMode::kTranslation;
  else
    throw pmc::bad_input("register: --mode " + mode + " must be rigid or translation");
  const std::string metric = args.get_or("--metric", "meansquares");
  if (metric == "meansquares")
    s.metric = pmc::recon::RegistrationMetric::kMeanSquares;
  else if (metric == "mattes")
    s.metric = pmc::recon::RegistrationMetric::kMattesMutualInformation;
  else
    throw pmc::bad_input("register: --metric " + metric + " must be meansquares or mattes");
  if (args.flag("--robust")) s.robust_passes = 2;
  if (args.flag("--flatten")) s.intensity = pmc::recon::RegistrationIntensity::kFlatten;
  s.flatten_sigma_voxels = args.get_double("--flatten-sigma-voxels", s.flatten_sigma_voxels);
  return s;
}

int run_register(pmc::cli::Args& args) {
  const auto& pos = args.positionals();
  if (pos.size() != 2)
    throw pmc::bad_input("register: expected FIXED and MOVING, got " + std::to_string(pos.size()) +
                         " arguments (see pmcsim register --help)");
  const auto settings = settings_from(args);
  const auto out = args.get("-o");
  const auto json = args.get("--json");
  args.finish();
  const pmc::recon::Image3 fixed = pmc::recon::read_nifti(pos[0]);
  const pmc::recon::Image3 moving = pmc::recon::read_nifti(pos[1]);
  const auto r = pmc::recon::register_images(fixed, moving, settings);
  std::cout << pmc::recon::registration_json(r, settings.mode);
  if (json) pmc::recon::write_registration_json(r, settings.mode, *json);
  if (out) pmc::recon::write_nifti(r.resampled, *out);
  return 0;
}

}  // namespace

PMC_REGISTER_COMMAND("register", "rigid/translation registration of two NIfTI images", kUsage,
                     {"--robust", "--flatten"}, run_register);
