// Side by side with `bart nufft` (Debian bart) on the same image and trajectory: a 256×228×32
// complex image (fig9's matrix) and fig9's 7296 lines × 512 samples (trajectory in cycles per FOV,
// BART's unit). Both are compared with the exact DTFT on a sample subset after fitting one complex
// scale (BART scales by 1/sqrt(N)); run as `bench_seqsim_bart [WORKDIR]`, figures on stdout.
// Conventions were checked with `bart nufft -s` (BART's exact DFT): it matches our DTFT (sign −1,
// centre N/2) to 3e-6, so BART's default NUFFT error (~4e-2, its small gridding kernel) is its
// accuracy, not a convention difference. "Matched accuracy" = our smallest kernel width whose error
// is at most BART's.
#include <chrono>
#include <cmath>
#include <complex>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "pmc/seqsim/nufft.hpp"
#include "pmc/seqsim/protocol.hpp"

namespace {

using cf = std::complex<float>;
const int kN[3] = {256, 228, 32};

void write_cfl(const std::string& base, const std::vector<long>& dims,
               const std::vector<cf>& data) {
  std::ofstream h(base + ".hdr");
  h << "# Dimensions\n";
  for (size_t i = 0; i < 16; ++i) h << (i < dims.size() ? dims[i] : 1) << (i < 15 ? " " : "\n");
  std::ofstream(base + ".cfl", std::ios::binary)
      .write(reinterpret_cast<const char*>(data.data()), std::streamsize(data.size() * sizeof(cf)));
}

std::vector<cf> read_cfl(const std::string& base, size_t n) {
  std::vector<cf> d(n);
  std::ifstream(base + ".cfl", std::ios::binary)
      .read(reinterpret_cast<char*>(d.data()), std::streamsize(n * sizeof(cf)));
  return d;
}

double seconds_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

// Error after the best complex scale a: min ‖a·x − ref‖/‖ref‖.
double fitted_error(const std::vector<std::complex<double>>& x,
                    const std::vector<std::complex<double>>& ref) {
  std::complex<double> xr = 0;
  double xx = 0, rr = 0;
  for (size_t i = 0; i < x.size(); ++i) {
    xr += std::conj(x[i]) * ref[i];
    xx += std::norm(x[i]);
    rr += std::norm(ref[i]);
  }
  const std::complex<double> a = xr / xx;
  double e = 0;
  for (size_t i = 0; i < x.size(); ++i) e += std::norm(a * x[i] - ref[i]);
  return std::sqrt(e / rr);
}

}  // namespace

int main(int argc, char** argv) {
  const std::string dir = argc > 1 ? argv[1] : "/tmp";
  const pmc::seqsim::Protocol p = pmc::seqsim::preset_protocol("fig9");
  const size_t nvox = size_t(kN[0]) * kN[1] * kN[2], nro = size_t(p.n_readout()),
               nl = size_t(p.n_lines());
  std::mt19937 rng(1);
  std::normal_distribution<float> g(0, 1);
  std::vector<cf> img(nvox);
  for (auto& v : img) v = {g(rng), g(rng)};
  // Trajectory in cycles per FOV: u·N with u = k·voxel.
  std::vector<cf> traj(3 * nro * nl);
  std::vector<std::array<double, 3>> u(nro * nl);
  for (size_t l = 0; l < nl; ++l) {
    int j, q;
    p.line_indices(int(l), j, q);
    for (size_t n = 0; n < nro; ++n) {
      const Eigen::Vector3d k = p.k_logical(j, q, double(n));
      for (int a = 0; a < 3; ++a) {
        u[l * nro + n][size_t(a)] = k[a] * p.voxel_mm[a];
        traj[3 * (l * nro + n) + size_t(a)] = float(k[a] * p.voxel_mm[a] * kN[a]);
      }
    }
  }
  write_cfl(dir + "/bart_img", {kN[0], kN[1], kN[2]}, img);
  write_cfl(dir + "/bart_traj", {3, long(nro), long(nl)}, traj);
  auto t0 = std::chrono::steady_clock::now();
  const int rc = std::system(
      ("bart nufft " + dir + "/bart_traj " + dir + "/bart_img " + dir + "/bart_ksp").c_str());
  const double t_bart = seconds_since(t0);
  const std::vector<cf> bart = rc == 0 ? read_cfl(dir + "/bart_ksp", nro * nl) : std::vector<cf>();

  std::printf("bart nufft: %.2f s (exit %d)\n", t_bart, rc);
  double bart_error = -1, matched_ratio = -1;
  int matched_width = 0;
  for (int width : {2, 3, 4, 7}) {
    t0 = std::chrono::steady_clock::now();
    pmc::seqsim::Nufft3 nufft({kN[0], kN[1], kN[2]}, 1, width, 2.0, 2);
    nufft.clear();
    nufft.load_basis(0, img.data());
    nufft.transform();
    std::vector<cf> ours(nro * nl);
    std::vector<std::thread> pool;
    for (int t = 0; t < 2; ++t)
      pool.emplace_back([&, t] {
        for (size_t i = size_t(t) * ours.size() / 2; i < size_t(t + 1) * ours.size() / 2; ++i)
          nufft.interpolate(u[i].data(), 0, 1, &ours[i]);
      });
    for (auto& th : pool) th.join();
    const double t_ours = seconds_since(t0);
    // Exact DTFT on a subset (separable sums).
    std::vector<std::complex<double>> ref, mine, theirs;
    for (size_t s = 0; s < 48; ++s) {
      const size_t i = (s * 7919 * 131) % ours.size();
      std::complex<double> acc = 0;
      for (int z = 0; z < kN[2]; ++z)
        for (int y = 0; y < kN[1]; ++y)
          for (int x = 0; x < kN[0]; ++x) {
            const double ph =
                -2 * M_PI *
                (u[i][0] * (x - kN[0] / 2) + u[i][1] * (y - kN[1] / 2) + u[i][2] * (z - kN[2] / 2));
            acc += std::complex<double>(
                       img[size_t(x) + size_t(kN[0]) * (size_t(y) + size_t(kN[1]) * size_t(z))]) *
                   std::polar(1.0, ph);
          }
      ref.push_back(acc);
      mine.push_back(ours[i]);
      if (!bart.empty()) theirs.push_back(bart[i]);
    }
    const double err = fitted_error(mine, ref);
    std::printf("ours W=%d: %.2f s incl. FFT (2 threads), error vs exact DTFT %.2e\n", width,
                t_ours, err);
    if (!bart.empty() && bart_error < 0) {
      bart_error = fitted_error(theirs, ref);
      std::printf("bart error vs exact DTFT (best complex scale) %.2e\n", bart_error);
    }
    if (!bart.empty()) std::printf("time ratio bart/ours(W=%d) %.1f\n", width, t_bart / t_ours);
    if (!bart.empty() && matched_width == 0 && err <= bart_error) {
      matched_width = width;
      matched_ratio = t_bart / t_ours;
    }
  }
  if (matched_width)
    std::printf("matched accuracy: ours W=%d (error <= bart's %.2e): bart/ours time ratio %.1f\n",
                matched_width, bart_error, matched_ratio);
  return 0;
}
