// pmcsim phantom: rasterise a built-in phantom (object frame at identity pose = scanner frame)
// and write its PD map, optionally with label, T1, T2* and susceptibility maps and the fields the
// engine applies to it (susceptibility and shim off-resonance, B1+, receive sensitivities).
#include <unistd.h>

#include <Eigen/Core>
#include <algorithm>
#include <complex>
#include <cstdint>
#include <filesystem>
#include <iostream>
#include <optional>
#include <sstream>
#include <thread>
#include <vector>

#include "command.hpp"
#include "pmc/core/error.hpp"
#include "pmc/core/limits.hpp"
#include "pmc/phantoms/phantom.hpp"
#include "pmc/phantoms/scanner.hpp"
#include "pmc/recon/nifti.hpp"
#include "pmc/seqsim/fine_object.hpp"

namespace {

namespace pp = pmc::phantoms;

constexpr const char* kUsage =
    "usage: pmcsim phantom [--name pineapple|sphere|ellipsoids|cylinder|rod|shepp-logan]\n"
    "                      [--matrix NX,NY,NZ] [--voxel-mm X,Y,Z] [--supersample N]\n"
    "                      [--maps PREFIX] [--b0-axis X,Y,Z] [--coils N] [-o OUT.nii.gz]\n"
    "Rasterises the phantom's proton density with partial-volume supersampling (default 2, i.e.\n"
    "2^3 sub-samples a voxel) on a grid centred at the isocentre (voxel N/2 at 0). Defaults:\n"
    "--name pineapple --matrix 256,160,128 --voxel-mm 1,1,1 -o NAME_pd.nii.gz.\n"
    "--maps PREFIX also writes, each PREFIX_*.nii.gz: labels, t1 (ms), t2star (ms), chi (ppm),\n"
    "and the fields the simulator applies at the identity pose with the default scanner at 3 T:\n"
    "b0_chi_hz (susceptibility field, Hz, its PD-weighted mean over the object taken out),\n"
    "b0_shim_hz (shim residual, Hz), b1 (relative B1+), and per receive coil K = 0..N-1\n"
    "coilK_mag and coilK_phase (rad) of the complex sensitivity (--coils N: the ring of\n"
    "`pmcsim scan --coils N`, default 8).\n"
    "--b0-axis X,Y,Z: B0's direction in the object frame for b0_chi_hz (normalised; default the\n"
    "scanner's B0 at the identity pose, 0,0,1). World coordinates are the scanner frame (RAS), mm.";

// Three comma-separated finite numbers; positive ones unless `any_sign`.
std::array<double, 3> parse_triplet(const std::string& option, const std::string& text,
                                    bool any_sign = false) {
  const std::string expected =
      any_sign ? " must be three finite numbers X,Y,Z" : " must be three positive numbers X,Y,Z";
  std::array<double, 3> v{};
  std::istringstream in(text);
  std::string part;
  int n = 0;
  while (std::getline(in, part, ',')) {
    char* end = nullptr;
    const double d = std::strtod(part.c_str(), &end);
    if (n >= 3 || part.empty() || *end != '\0' || !std::isfinite(d) || (!any_sign && d <= 0))
      throw pmc::bad_input("phantom: " + option + "=" + text + expected);
    v[std::size_t(n++)] = d;
  }
  if (n != 3 || text.ends_with(','))
    throw pmc::bad_input("phantom: " + option + "=" + text + expected);
  return v;
}

// --b0-axis: a direction, normalised; the default is the scanner's B0 at the identity pose.
Eigen::Vector3d parse_b0_axis(const std::optional<std::string>& text,
                              const pp::ScannerGeometry& scanner) {
  if (!text) return scanner.b0_direction();
  const auto v = parse_triplet("--b0-axis", *text, true);
  const Eigen::Vector3d b(v[0], v[1], v[2]);
  const double scale = b.cwiseAbs().maxCoeff();  // first, so that 1e300,1e300,0 does not overflow
  if (!(scale > 0))
    throw pmc::bad_input("phantom: --b0-axis=" + *text + " must be a non-zero direction X,Y,Z");
  return (b / scale).normalized();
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

// Runs body(k0, k1) over slabs of z-slices [k0, k1) on up to `threads` std::threads.
template <class F>
void parallel_slices(int nz, int threads, const F& body) {
  const int n = std::clamp(threads, 1, std::max(1, nz));
  std::vector<std::thread> pool;
  pool.reserve(std::size_t(n));
  for (int t = 0; t < n; ++t) pool.emplace_back([&, t] { body(nz * t / n, nz * (t + 1) / n); });
  for (auto& th : pool) th.join();
}

// The off-resonance, B1+ and receive maps the engine applies to this phantom at the identity pose
// (object frame = scanner frame), on `grid`: its own code for each — dipole_maps combined by
// dipole_field_ppm, the scanner model's shim, B1+ and coil terms.
void write_fields(const pp::Phantom& ph, const pp::Grid3& grid, const std::vector<float>& pd,
                  const pp::ScannerGeometry& scanner, const Eigen::Vector3d& b0_object,
                  const std::string& prefix) {
  const int threads =
      std::clamp(int(std::thread::hardware_concurrency()), 1, pmc::core::kMaxThreads);
  pmc::seqsim::FineObject obj;
  obj.grid = grid;
  obj.m0 = pd;
  for (std::size_t v = 0; v < pd.size(); ++v)
    if (pd[v] != 0.0f) obj.active.push_back(std::uint32_t(v));
  obj.dipole_ppm = pmc::seqsim::dipole_maps(ph, grid, threads);
  // The engine's centre frequency: the object's mean field (here PD-weighted) is taken out.
  const double hz_per_ppm = scanner.larmor_hz_per_ppm();
  const double centre_hz = pmc::seqsim::mean_object_field_hz(obj, b0_object, hz_per_ppm);
  const std::size_t nv = grid.size();
  std::vector<float> chi_hz(nv), shim_hz(nv), b1(nv);
  const std::size_t nc = scanner.coils.size();
  std::vector<std::vector<float>> mag(nc, std::vector<float>(nv)),
      phase(nc, std::vector<float>(nv));
  parallel_slices(grid.n[2], threads, [&](int k0, int k1) {
    for (int k = k0; k < k1; ++k)
      for (int j = 0; j < grid.n[1]; ++j)
        for (int i = 0; i < grid.n[0]; ++i) {
          const std::size_t v = grid.index(i, j, k);
          const Eigen::Vector3d x = grid.position_mm(i, j, k);  // x_S = x_O at the identity pose
          chi_hz[v] = float(
              hz_per_ppm * pmc::seqsim::dipole_field_ppm(obj.dipole_ppm, v, b0_object) - centre_hz);
          shim_hz[v] = float(scanner.shim_residual_hz(x));
          b1[v] = float(scanner.b1_scale(x));
          for (std::size_t c = 0; c < nc; ++c) {
            const auto s = std::complex<float>(scanner.coil_sensitivity(int(c), x));
            mag[c][v] = std::abs(s);
            phase[c][v] = std::arg(s);
          }
        }
  });
  obj = {};  // the six dipole maps are no longer needed
  pmc::recon::write_nifti(image_of(grid, std::move(chi_hz)), prefix + "_b0_chi_hz.nii.gz");
  pmc::recon::write_nifti(image_of(grid, std::move(shim_hz)), prefix + "_b0_shim_hz.nii.gz");
  pmc::recon::write_nifti(image_of(grid, std::move(b1)), prefix + "_b1.nii.gz");
  for (std::size_t c = 0; c < nc; ++c) {
    const std::string coil = prefix + "_coil" + std::to_string(c);
    pmc::recon::write_nifti(image_of(grid, std::move(mag[c])), coil + "_mag.nii.gz");
    pmc::recon::write_nifti(image_of(grid, std::move(phase[c])), coil + "_phase.nii.gz");
  }
  std::cout << "wrote " << prefix << "_{b0_chi_hz,b0_shim_hz,b1}.nii.gz and " << prefix
            << "_coil{0.." << nc - 1 << "}_{mag,phase}.nii.gz (B0 along " << b0_object.x() << ","
            << b0_object.y() << "," << b0_object.z() << " in the object frame)\n";
}

int run_phantom(pmc::cli::Args& args) {
  const std::string name = args.get_or("--name", "pineapple");
  const auto matrix = parse_triplet("--matrix", args.get_or("--matrix", "256,160,128"));
  const auto voxel = parse_triplet("--voxel-mm", args.get_or("--voxel-mm", "1,1,1"));
  const long ss = args.get_int("--supersample", 2);
  const auto maps = args.get("--maps");
  const auto b0_axis_text = args.get("--b0-axis");
  const bool coils_given = args.get("--coils").has_value();
  const long coils = args.get_int("--coils", 8);
  const std::string out = args.get_or("-o", name + "_pd.nii.gz");
  args.finish();
  if (coils < 1 || coils > pmc::core::kMaxCoils)
    throw pmc::bad_input("phantom: --coils=" + std::to_string(coils) + " must be in " +
                         pmc::core::range_text(pmc::core::kMaxCoils));
  const pp::ScannerGeometry scanner = pp::ScannerGeometry::defaults(int(coils));
  const Eigen::Vector3d b0_object = parse_b0_axis(b0_axis_text, scanner);
  if (!maps && (b0_axis_text || coils_given))
    throw pmc::bad_input(std::string("phantom: ") + (b0_axis_text ? "--b0-axis" : "--coils") +
                         " sets the field maps of --maps PREFIX, which is not given");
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
  if (maps && grid.size() > std::size_t(UINT32_MAX))
    throw pmc::bad_input("phantom: --maps on a " + std::to_string(n[0]) + "x" +
                         std::to_string(n[1]) + "x" + std::to_string(n[2]) +
                         " grid: the field maps take at most 2^32 voxels");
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
  write_fields(ph, grid, pd, scanner, b0_object, prefix);
  return 0;
}

}  // namespace

PMC_REGISTER_COMMAND("phantom",
                     "rasterise a built-in phantom to NIfTI (PD, optional tissue and field maps)",
                     kUsage, {}, run_phantom);
