// pmcsim phantom: rasterise a built-in phantom (object frame at identity pose = scanner frame)
// and write its PD map, optionally with label, T1, T2* and susceptibility maps.
#include <unistd.h>

#include <filesystem>
#include <iostream>
#include <sstream>

#include "command.hpp"
#include "pmc/core/error.hpp"
#include "pmc/core/limits.hpp"
#include "pmc/phantoms/phantom.hpp"
#include "pmc/recon/nifti.hpp"

namespace {

namespace pp = pmc::phantoms;

constexpr const char* kUsage =
    "usage: pmcsim phantom [--name pineapple|sphere|ellipsoids|cylinder|shepp-logan]\n"
    "                      [--matrix NX,NY,NZ] [--voxel-mm X,Y,Z] [--supersample N]\n"
    "                      [--maps PREFIX] [-o OUT.nii.gz]\n"
    "Rasterises the phantom's proton density with partial-volume supersampling (default 2, i.e.\n"
    "2^3 sub-samples a voxel) on a grid centred at the isocentre (voxel N/2 at 0). Defaults:\n"
    "--name pineapple --matrix 256,160,128 --voxel-mm 1,1,1 -o NAME_pd.nii.gz.\n"
    "--maps PREFIX also writes PREFIX_labels, PREFIX_t1 (ms), PREFIX_t2star (ms) and\n"
    "PREFIX_chi (ppm) .nii.gz. World coordinates are the scanner frame (RAS), mm.";

std::array<double, 3> parse_triplet(const std::string& option, const std::string& text) {
  std::array<double, 3> v{};
  std::istringstream in(text);
  std::string part;
  int n = 0;
  while (std::getline(in, part, ',')) {
    char* end = nullptr;
    const double d = std::strtod(part.c_str(), &end);
    if (n >= 3 || part.empty() || *end != '\0' || !std::isfinite(d) || d <= 0)
      throw pmc::bad_input("phantom: " + option + "=" + text +
                           " must be three positive numbers X,Y,Z");
    v[std::size_t(n++)] = d;
  }
  if (n != 3)
    throw pmc::bad_input("phantom: " + option + "=" + text +
                         " must be three positive numbers X,Y,Z");
  return v;
}

void check_output_path(const std::string& path) {
  const bool nifti = path.ends_with(".nii") || path.ends_with(".nii.gz");
  if (!nifti) throw pmc::bad_input("phantom: output " + path + " must end in .nii or .nii.gz");
  std::filesystem::path dir = std::filesystem::path(path).parent_path();
  if (dir.empty()) dir = ".";
  if (!std::filesystem::is_directory(dir) || ::access(dir.c_str(), W_OK) != 0)
    throw pmc::bad_input("phantom: output " + path + ": directory " + dir.string() +
                         " does not exist or is not writable");
}

pmc::recon::Image3 image_of(const pp::Grid3& g, std::vector<float> data) {
  pmc::recon::Image3 img;
  img.n = g.n;
  img.spacing_mm = g.spacing_mm;
  img.origin_mm = g.origin_mm;
  img.direction = g.direction;
  img.data = std::move(data);
  return img;
}

int run_phantom(pmc::cli::Args& args) {
  const std::string name = args.get_or("--name", "pineapple");
  const auto matrix = parse_triplet("--matrix", args.get_or("--matrix", "256,160,128"));
  const auto voxel = parse_triplet("--voxel-mm", args.get_or("--voxel-mm", "1,1,1"));
  const long ss = args.get_int("--supersample", 2);
  const auto maps = args.get("--maps");
  const std::string out = args.get_or("-o", name + "_pd.nii.gz");
  args.finish();
  std::array<int, 3> n{};
  for (std::size_t a = 0; a < 3; ++a) {
    if (matrix[a] != std::floor(matrix[a]) || matrix[a] > pmc::core::kMaxMatrix)
      throw pmc::bad_input("phantom: --matrix entries must be integers in " +
                           pmc::core::range_text(pmc::core::kMaxMatrix));
    n[a] = int(matrix[a]);
  }
  if (ss < 1 || ss > pmc::core::kMaxRasterSupersample)
    throw pmc::bad_input("phantom: --supersample=" + std::to_string(ss) + " must be in " +
                         pmc::core::range_text(pmc::core::kMaxRasterSupersample));
  const pp::Phantom ph = pp::make_phantom(name);
  check_output_path(out);
  const std::string prefix = maps.value_or("");
  if (maps) check_output_path(prefix + "_labels.nii.gz");
  const pp::Grid3 grid = pp::Grid3::centred(n, Eigen::Vector3d(voxel[0], voxel[1], voxel[2]));
  const auto pd =
      pp::rasterize(ph, grid, pp::tissue_property(ph, pp::TissueProperty::kPd), int(ss), true);
  pmc::recon::write_nifti(image_of(grid, pd), out);
  std::cout << "wrote " << out << " (" << name << ", " << n[0] << "x" << n[1] << "x" << n[2]
            << ")\n";
  if (!maps) return 0;
  const auto labels = pp::rasterize_labels(ph, grid);
  pmc::recon::write_nifti(image_of(grid, std::vector<float>(labels.begin(), labels.end())),
                          prefix + "_labels.nii.gz");
  const std::pair<const char*, pp::TissueProperty> props[] = {
      {"_t1", pp::TissueProperty::kT1},
      {"_t2star", pp::TissueProperty::kT2star},
      {"_chi", pp::TissueProperty::kChi}};
  for (const auto& [suffix, what] : props)
    pmc::recon::write_nifti(image_of(grid, pp::rasterize_property(ph, grid, what, int(ss))),
                            prefix + suffix + ".nii.gz");
  std::cout << "wrote " << prefix << "_{labels,t1,t2star,chi}.nii.gz\n";
  return 0;
}

}  // namespace

PMC_REGISTER_COMMAND("phantom", "rasterise a built-in phantom to NIfTI (PD, optional tissue maps)",
                     kUsage, {}, run_phantom);
