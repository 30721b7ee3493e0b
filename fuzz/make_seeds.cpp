// Writes the binary seed corpus fuzz/corpus/fuzz_nifti, and ISMRMRD files for fuzz_ismrmrd's seeds
// (CORPUS_ROOT/fuzz_ismrmrd_raw/, not a corpus: fuzz_make_ismrmrd_seeds converts them into
// fuzz_ismrmrd's input layout), with the project's own writers, so seeds follow the formats as the
// code writes them:
//   build/fuzz/fuzz/fuzz_make_seeds fuzz/corpus
//   build/fuzz/fuzz/fuzz_make_ismrmrd_seeds fuzz/corpus/fuzz_ismrmrd
//   fuzz/corpus/fuzz_ismrmrd_raw/*.h5 rm -r fuzz/corpus/fuzz_ismrmrd_raw
// Text seeds (CSV, TOML) are written by hand and live beside them.
#include <cstdio>
#include <filesystem>
#include <string>

#include "pmc/recon/nifti.hpp"
#include "synthetic_raw.hpp"

namespace {

void write_raw(const std::string& dir, const std::string& name, int nx, int ny, int nz, int coils) {
  std::vector<std::complex<double>> sens;
  for (int c = 0; c < coils; ++c) sens.emplace_back(1.0 / (c + 1), 0.25 * c);
  const auto ks = pmc::test::point_kspace(nx, ny, nz, {64, 32, 16}, {{{3, -2, 1}, {5, 0}}}, sens);
  const std::string path = dir + "/" + name;
  std::filesystem::remove(path);
  pmc::test::write_conventions_ismrmrd(ks, path);
}

void write_image(const std::string& dir, const std::string& name, int nx, int ny, int nz) {
  pmc::recon::Image3 img;
  img.n = {nx, ny, nz};
  img.spacing_mm = {1.5, 2.0, 4.0};
  img.origin_mm = {-10, 5, 2};
  img.data.resize(img.size());
  for (std::size_t i = 0; i < img.data.size(); ++i) img.data[i] = float(i % 7) - 2.5f;
  pmc::recon::write_nifti(img, dir + "/" + name);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: fuzz_make_seeds CORPUS_ROOT\n");
    return 2;
  }
  const std::string root = argv[1];
  std::filesystem::create_directories(root + "/fuzz_ismrmrd_raw");
  std::filesystem::create_directories(root + "/fuzz_nifti");
  write_raw(root + "/fuzz_ismrmrd_raw", "seed_8x4x2_1coil.h5", 8, 4, 2, 1);
  write_raw(root + "/fuzz_ismrmrd_raw", "seed_4x2x1_2coil.h5", 4, 2, 1, 2);
  write_image(root + "/fuzz_nifti", "seed_4x3x2.nii", 4, 3, 2);
  write_image(root + "/fuzz_nifti", "seed_2x2x1.nii.gz", 2, 2, 1);
  return 0;
}
