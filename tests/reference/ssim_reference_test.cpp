// The project's 3D SSIM (recon::ssim) on real image pairs against Wang et al. (2004) written here
// by brute force over each voxel's window, and against scikit-image's
// skimage.metrics.structural_similarity (Debian's python3-skimage under /usr/bin/python3) with the
// parameters matched (docs/references.md, "SSIM"):
//   - Gaussian window of σ voxels per axis, weights normalised to sum 1, population (biased)
//     moments: skimage's gaussian_weights=True, use_sample_covariance=False;
//   - C1 = (K1·L)², C2 = (K2·L)², K1 = 0.01, K2 = 0.03, L = max(reference): skimage's data_range;
//   - one 3D window (channel_axis=None), the mean over a mask of voxels whose windows lie inside
//     the volume, so neither implementation's border rule (the project renormalises the truncated
//     window, skimage reflects) enters;
//   - the window's radius: the project truncates at ceil(3.5σ), skimage at int(3.5σ + 0.5) (6 and 5
//     voxels at σ = 1.5, both 7 at σ = 2): σ = 2 compares like with like, and at σ = 1.5 the brute
//     force at each radius separates the truncation from the rest.
#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "pmc/phantoms/phantom.hpp"
#include "pmc/recon/compare.hpp"

using namespace pmc;

namespace {

// Images on a 56 × 40 × 40 grid of 4 mm (the pineapple with its crown; PD values).
recon::Image3 phantom_image(const phantoms::Phantom& ph) {
  const phantoms::Grid3 g =
      phantoms::Grid3::centred({56, 40, 40}, Eigen::Vector3d::Constant(4.0), {16, 0, 0});
  recon::Image3 img;
  img.n = g.n;
  img.spacing_mm = g.spacing_mm;
  img.origin_mm = g.origin_mm;
  img.data = phantoms::rasterize(
      ph, g, phantoms::tissue_property(ph, phantoms::TissueProperty::kPd), 2, true);
  return img;
}

// Separable Gaussian blur of σ voxels, zero outside the volume (a degraded copy; any blur will do).
recon::Image3 blurred(const recon::Image3& in, double sigma) {
  recon::Image3 out = in;
  const int r = int(std::ceil(3 * sigma));
  for (int axis = 0; axis < 3; ++axis) {
    const recon::Image3 src = out;
    for (int k = 0; k < in.n[2]; ++k)
      for (int j = 0; j < in.n[1]; ++j)
        for (int i = 0; i < in.n[0]; ++i) {
          double acc = 0, ws = 0;
          for (int t = -r; t <= r; ++t) {
            int p[3] = {i, j, k};
            p[axis] += t;
            const double w = std::exp(-0.5 * t * t / (sigma * sigma));
            ws += w;
            if (p[axis] >= 0 && p[axis] < in.n[size_t(axis)])
              acc += w * double(src.at(p[0], p[1], p[2]));
          }
          out.at(i, j, k) = float(acc / ws);
        }
  }
  return out;
}

// Gaussian noise of SD `sd` from a fixed splitmix64 stream and Box–Muller (the same on every
// platform).
recon::Image3 noisy(const recon::Image3& in, double sd) {
  recon::Image3 out = in;
  std::uint64_t s = 12345;
  auto uniform = [&s] {
    std::uint64_t z = (s += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    z ^= z >> 31;
    return (double(z >> 11) + 0.5) / 9007199254740992.0;
  };
  for (float& v : out.data)
    v = float(double(v) +
              sd * std::sqrt(-2 * std::log(uniform())) * std::cos(2 * M_PI * uniform()));
  return out;
}

double max_of(const recon::Image3& img) {
  return double(*std::max_element(img.data.begin(), img.data.end()));
}

// The window of Wang et al. (2004), Section III-C: w(t) = exp(−|t|²/2σ²) at every offset t of the
// cube |t_a| ≤ radius (each weight taken directly, not as a product of axes), normalised to sum 1.
struct Window {
  int radius;
  std::vector<double> w;
  Window(double sigma, int r) : radius(r) {
    double sum = 0;
    for (int c = -r; c <= r; ++c)
      for (int b = -r; b <= r; ++b)
        for (int a = -r; a <= r; ++a) {
          w.push_back(std::exp(-double(a * a + b * b + c * c) / (2 * sigma * sigma)));
          sum += w.back();
        }
    for (double& v : w) v /= sum;
  }
};

// Wang et al. (2004), Eq. 13 with the weighted statistics of Eqs. 14–16 (population moments) at
// voxel (i, j, k), C1 = (K1·L)², C2 = (K2·L)².
double wang_ssim_at(const recon::Image3& x, const recon::Image3& y, int i, int j, int k,
                    const Window& win, double L, double k1, double k2) {
  double mx = 0, my = 0, mxx = 0, myy = 0, mxy = 0;
  const int r = win.radius;
  size_t n = 0;
  for (int c = -r; c <= r; ++c)
    for (int b = -r; b <= r; ++b)
      for (int a = -r; a <= r; ++a, ++n) {
        const double w = win.w[n];
        const double u = double(x.at(i + a, j + b, k + c)), v = double(y.at(i + a, j + b, k + c));
        mx += w * u;
        my += w * v;
        mxx += w * u * u;
        myy += w * v * v;
        mxy += w * u * v;
      }
  const double vx = mxx - mx * mx, vy = myy - my * my, cxy = mxy - mx * my;
  const double c1 = (k1 * L) * (k1 * L), c2 = (k2 * L) * (k2 * L);
  return (2 * mx * my + c1) * (2 * cxy + c2) / ((mx * mx + my * my + c1) * (vx + vy + c2));
}

struct Pairs {
  recon::Image3 ref;
  std::vector<std::pair<std::string, recon::Image3>> images;
  std::vector<unsigned char> mask;  // object, windows inside the volume, every 5th voxel
  std::vector<std::array<int, 3>> voxels;
};

constexpr int kMaxRadius = 7;  // the largest window radius compared (σ = 2)

Pairs make_pairs() {
  Pairs p;
  const phantoms::Phantom ph = phantoms::make_phantom("pineapple");
  p.ref = phantom_image(ph);
  const double L = max_of(p.ref);
  const Eigen::Matrix3d A =
      Eigen::AngleAxisd(10 * M_PI / 180, Eigen::Vector3d(0.3, 0.5, 0.8).normalized())
          .toRotationMatrix();
  const Eigen::Vector3d c(0, -3, 4);  // the wobbler's pivot
  p.images.emplace_back("rotated 10 deg", phantom_image(phantoms::transformed(ph, A, c - A * c)));
  p.images.emplace_back("blurred", blurred(p.ref, 1.0));
  p.images.emplace_back("noisy", noisy(p.ref, 0.05 * L));
  recon::Image3 scaled = p.ref;
  for (float& v : scaled.data) v = float(0.85 * double(v) + 0.03 * L);
  p.images.emplace_back("scaled", scaled);
  p.mask.assign(p.ref.size(), 0);
  const int m = kMaxRadius;
  for (int k = m; k < p.ref.n[2] - m; ++k)
    for (int j = m; j < p.ref.n[1] - m; ++j)
      for (int i = m; i < p.ref.n[0] - m; ++i)
        if (double(p.ref.at(i, j, k)) > 0.1 * L && (i + 2 * j + 3 * k) % 5 == 0) {
          p.mask[p.ref.index(i, j, k)] = 1;
          p.voxels.push_back({i, j, k});
        }
  return p;
}

const Pairs& pairs() {
  static const Pairs p = make_pairs();
  return p;
}

int project_radius(double sigma) { return int(std::ceil(3.5 * sigma)); }
int skimage_radius(double sigma) { return int(3.5 * sigma + 0.5); }

TEST(SsimReference, ProjectSsimAgainstWang2004ByBruteForce) {
  const Pairs& p = pairs();
  ASSERT_GT(p.voxels.size(), 1000u);
  const double L = max_of(p.ref);
  double worst = 0;
  for (double sigma : {1.5, 2.0})
    for (const auto& [name, img] : p.images) {
      recon::SsimSettings s;
      s.sigma_voxels = sigma;
      const double project = recon::ssim(img, p.ref, p.mask, s);
      const Window win(sigma, project_radius(sigma));
      double sum = 0;
      for (const auto& v : p.voxels)
        sum += wang_ssim_at(img, p.ref, v[0], v[1], v[2], win, L, 0.01, 0.03);
      const double direct = sum / double(p.voxels.size());
      std::printf(
          "SSIM %-14s sigma %.1f (radius %d): project %.12f, Wang 2004 direct %.12f, "
          "|diff| %.1e\n",
          name.c_str(), sigma, project_radius(sigma), project, direct, std::abs(project - direct));
      worst = std::max(worst, std::abs(project - direct));
    }
  std::printf("SSIM project vs Wang 2004 direct over %zu voxels: max |diff| %.1e (bound 1e-12)\n",
              p.voxels.size(), worst);
  // Double rounding of two summation orders (separable passes against one 3D sum); the bound is
  // far above the measured figure on purpose: an error in a constant or the window is ≥ 1e-6.
  EXPECT_LE(worst, 1e-12);
}

// Runs skimage on the pairs; the maps per (image, σ) in the order of p.images × {1.5, 2.0}, each
// in the volume's memory order. Empty with the reason when skimage is unavailable.
std::vector<std::vector<double>> skimage_maps(const Pairs& p, std::string& why) {
  if (std::system("/usr/bin/python3 -c 'import skimage.metrics' >/dev/null 2>&1") != 0) {
    why =
        "scikit-image is not importable by /usr/bin/python3 (Debian python3-skimage, "
        "scripts/install-deps.sh)";
    return {};
  }
  const auto dir =
      std::filesystem::temp_directory_path() / ("pmc_ssim_reference_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  auto write = [&](const std::string& file, const recon::Image3& img) {
    std::vector<double> d(img.data.begin(), img.data.end());
    std::ofstream(dir / file, std::ios::binary)
        .write(reinterpret_cast<const char*>(d.data()), std::streamsize(d.size() * sizeof(double)));
  };
  write("ref.f64", p.ref);
  for (size_t i = 0; i < p.images.size(); ++i)
    write("a" + std::to_string(i) + ".f64", p.images[i].second);
  {
    std::ofstream py(dir / "ssim.py");
    py << "import sys\n"
          "import numpy as np\n"
          "from skimage.metrics import structural_similarity\n"
          "d, nx, ny, nz, L, count = sys.argv[1], *map(int, sys.argv[2:5]), float(sys.argv[5]), "
          "int(sys.argv[6])\n"
          "ref = np.fromfile(d + '/ref.f64', '<f8').reshape(nz, ny, nx)\n"
          "for i in range(count):\n"
          "    a = np.fromfile(d + '/a%d.f64' % i, '<f8').reshape(nz, ny, nx)\n"
          "    for sigma in (1.5, 2.0):\n"
          "        _, S = structural_similarity(a, ref, gaussian_weights=True, sigma=sigma,\n"
          "            use_sample_covariance=False, data_range=L, K1=0.01, K2=0.03, full=True)\n"
          "        S.astype('<f8').tofile(d + '/s%d_%.1f.f64' % (i, sigma))\n";
  }
  char L[64];
  std::snprintf(L, sizeof L, "%.17g", max_of(p.ref));
  const std::string cmd = "/usr/bin/python3 " + (dir / "ssim.py").string() + " " + dir.string() +
                          " " + std::to_string(p.ref.n[0]) + " " + std::to_string(p.ref.n[1]) +
                          " " + std::to_string(p.ref.n[2]) + " " + L + " " +
                          std::to_string(p.images.size());
  std::vector<std::vector<double>> maps;
  if (std::system(cmd.c_str()) == 0) {
    for (size_t i = 0; i < p.images.size(); ++i)
      for (const char* sigma : {"1.5", "2.0"}) {
        std::vector<double> m(p.ref.size());
        std::ifstream in(dir / ("s" + std::to_string(i) + "_" + sigma + ".f64"), std::ios::binary);
        in.read(reinterpret_cast<char*>(m.data()), std::streamsize(m.size() * sizeof(double)));
        if (!in) m.clear();
        maps.push_back(m);
      }
  }
  std::filesystem::remove_all(dir);
  if (maps.empty()) why = "skimage ran but failed: " + cmd;
  return maps;
}

TEST(SsimReference, ProjectSsimAgainstScikitImage) {
  const Pairs& p = pairs();
  std::string why;
  const auto maps = skimage_maps(p, why);
  if (maps.empty()) GTEST_SKIP() << why;
  const double L = max_of(p.ref);
  double worst_like = 0, worst_truncation = 0, worst_direct = 0;
  for (size_t i = 0; i < p.images.size(); ++i) {
    const auto& [name, img] = p.images[i];
    for (int si = 0; si < 2; ++si) {
      const double sigma = si == 0 ? 1.5 : 2.0;
      const std::vector<double>& map = maps[2 * i + size_t(si)];
      ASSERT_EQ(map.size(), p.ref.size()) << name << " sigma " << sigma;
      // skimage's map against the brute force at skimage's own radius, voxel by voxel.
      const Window win(sigma, skimage_radius(sigma));
      double sk = 0, map_diff = 0;
      for (const auto& v : p.voxels) {
        const double s = map[p.ref.index(v[0], v[1], v[2])];
        sk += s;
        map_diff = std::max(
            map_diff, std::abs(s - wang_ssim_at(img, p.ref, v[0], v[1], v[2], win, L, 0.01, 0.03)));
      }
      sk /= double(p.voxels.size());
      recon::SsimSettings s;
      s.sigma_voxels = sigma;
      const double project = recon::ssim(img, p.ref, p.mask, s);
      const double diff = std::abs(project - sk);
      std::printf(
          "SSIM %-14s sigma %.1f: project %.10f (radius %d), skimage %.10f (radius %d), "
          "|diff| %.1e; skimage map vs Wang 2004 direct at radius %d: max %.1e\n",
          name.c_str(), sigma, project, project_radius(sigma), sk, skimage_radius(sigma), diff,
          skimage_radius(sigma), map_diff);
      worst_direct = std::max(worst_direct, map_diff);
      if (project_radius(sigma) == skimage_radius(sigma))
        worst_like = std::max(worst_like, diff);
      else
        worst_truncation = std::max(worst_truncation, diff);
    }
  }
  std::printf(
      "SSIM vs skimage: same window (sigma 2) max |diff| %.1e (bound 1e-12); project's "
      "radius 6 vs skimage's 5 (sigma 1.5) max |diff| %.1e (bound 2e-3); skimage map vs "
      "brute force max %.1e (bound 1e-11)\n",
      worst_like, worst_truncation, worst_direct);
  // Same window and constants: double rounding only. The mean's bound is far above its measured
  // 3e-15 on purpose (a constant or window error is ≥ 1e-6); a single voxel's SSIM, with its
  // variances a difference of large moments, rounds to a few 1e-12.
  EXPECT_LE(worst_like, 1e-12);
  EXPECT_LE(worst_direct, 1e-11);
  // The project's 13-tap window keeps the shell at 6 voxels (weights e^{−8} ≈ 3e-4 of the
  // centre's, 5e-4 of the window's weight) that skimage's and Wang's 11-tap window drops: a real
  // difference of the two definitions, 1.3e-3 at most here (docs/references.md).
  EXPECT_LE(worst_truncation, 2e-3);
}

}  // namespace
