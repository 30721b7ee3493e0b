// The susceptibility field against the analytic fields of a sphere and of an infinite cylinder
// (docs/references.md, "Susceptibility (B0)"). The field is the one `pmcsim phantom --maps` writes
// (PREFIX_b0_chi_hz.nii.gz, the engine's dipole maps combined with B0's direction), read back with
// the NIfTI reader; the expectations are derived here from magnetostatics.
//
// Weak-susceptibility limit: a region of Δχ against its surroundings carries the magnetisation
// μ0·M = Δχ·B0 (SI χ). A nucleus sees the macroscopic field less the field of its Lorentz sphere,
// (2/3)μ0·M inside matter. With b̂ = B0/|B0|, the relative field is ΔB/B0 = b̂·B_macro/|B0| − (2/3)·
// (χ where the nucleus sits); a constant does not matter (the k = 0 term is dropped).
//
// Sphere (radius a): inside, B_macro = (2/3)μ0·M, so ΔB/B0 = 2Δχ/3 − 2Δχ/3 = 0. Outside, the
// field of the dipole m = (4/3)πa³·M, b̂·B = μ0·m/(4πr³)·(3cos²θ − 1):
//   ΔB/B0 = (Δχ/3)(a/r)³(3cos²θ − 1), θ the angle between x and b̂.
// Infinite cylinder (radius a, axis â at θ to b̂): split M = M cosθ·â + M sinθ·ê⊥. The axial part
// has no demagnetising field (B = μ0·M∥ inside, 0 outside); the transverse part has the
// demagnetising factor 1/2 (B = μ0·M⊥/2 inside) and outside the 2D dipole
// B = μ0(a²/2ρ²)(2(M⊥·ρ̂)ρ̂ − M⊥). Inside, b̂·B/|B0| − 2Δχ/3 = Δχ(cos²θ + sin²θ/2 − 2/3):
//   ΔB/B0 = (Δχ/6)(3cos²θ − 1)        (Δχ/3 at 0°, −Δχ/6 at 90°);
// outside, with φ the angle from B0's projection on the plane normal to â:
//   ΔB/B0 = (Δχ/2)·sin²θ·(a/ρ)²·cos 2φ  (zero at 0°).
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "pmc/phantoms/phantom.hpp"
#include "pmc/recon/nifti.hpp"

namespace fs = std::filesystem;

namespace {

using V = Eigen::Vector3d;

constexpr double kPi = 3.14159265358979323846;
// Proton γ/2π (CODATA 2018) at 3 T: Hz of off-resonance per ppm of B0.
constexpr double kHzPerPpm = 42.577478518 * 3.0;

int run(const std::string& args) {
  const std::string cmd = std::string(PMCSIM_EXE) + " " + args + " >/dev/null 2>&1";
  return WEXITSTATUS(std::system(cmd.c_str()));
}

std::string b_text(const V& b) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "%.17g,%.17g,%.17g", b.x(), b.y(), b.z());
  return buf;
}

// `pmcsim phantom NAME --maps` on a centred grid of n voxels of h mm, B0 along b (object frame):
// the susceptibility field it writes, Hz.
pmc::recon::Image3 field_map(const std::string& tag, const std::string& name,
                             const std::array<int, 3>& n, double h, const V& b) {
  const fs::path dir = fs::temp_directory_path() / ("pmc_reference_susceptibility_" + tag);
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string prefix = (dir / "m").string();
  const std::string hs = std::to_string(h);
  const int rc = run("phantom --name " + name + " --matrix " + std::to_string(n[0]) + "," +
                     std::to_string(n[1]) + "," + std::to_string(n[2]) + " --voxel-mm " + hs + "," +
                     hs + "," + hs + " --supersample 1 --coils 1 --maps " + prefix + " --b0-axis " +
                     b_text(b) + " -o " + (dir / "pd.nii.gz").string());
  EXPECT_EQ(rc, 0) << name;
  pmc::recon::Image3 img;
  if (rc == 0) img = pmc::recon::read_nifti(prefix + "_b0_chi_hz.nii.gz");
  fs::remove_all(dir);
  return img;
}

double delta_chi_ppm(const std::string& phantom) {
  const auto ph = pmc::phantoms::make_phantom(phantom);
  return ph.tissues.at(1).chi_ppm - ph.tissues.at(0).chi_ppm;  // the gel against the air around
}

struct Errors {
  double rms_ppm = 0, max_ppm = 0;
  long voxels = 0;
};

// Measured (Hz → ppm) minus expected over the voxels `in_region` selects, after removing their
// mean difference (the constant the dropped k = 0 term leaves free).
Errors compare(const pmc::recon::Image3& img, const std::function<bool(const V&)>& in_region,
               const std::function<double(const V&)>& expected_ppm) {
  std::vector<double> d;
  for (int k = 0; k < img.n[2]; ++k)
    for (int j = 0; j < img.n[1]; ++j)
      for (int i = 0; i < img.n[0]; ++i) {
        const V x = img.position_mm(i, j, k);
        if (in_region(x)) d.push_back(double(img.at(i, j, k)) / kHzPerPpm - expected_ppm(x));
      }
  Errors e;
  e.voxels = long(d.size());
  if (d.empty()) return e;
  double mean = 0;
  for (double v : d) mean += v / double(d.size());
  for (double v : d) {
    e.rms_ppm += (v - mean) * (v - mean) / double(d.size());
    e.max_ppm = std::max(e.max_ppm, std::abs(v - mean));
  }
  e.rms_ppm = std::sqrt(e.rms_ppm);
  return e;
}

void report(const std::string& what, const Errors& e, double rms_bound_ppm, double max_bound_ppm) {
  std::printf(
      "%s: RMS %.3g ppm (%.3g Hz), max %.3g ppm (%.3g Hz) over %ld voxels; bounds RMS %.3g ppm "
      "(%.3g Hz), max %.3g ppm (%.3g Hz)\n",
      what.c_str(), e.rms_ppm, e.rms_ppm * kHzPerPpm, e.max_ppm, e.max_ppm * kHzPerPpm, e.voxels,
      rms_bound_ppm, rms_bound_ppm * kHzPerPpm, max_bound_ppm, max_bound_ppm * kHzPerPpm);
  EXPECT_GT(e.voxels, 1000) << what;
  EXPECT_LT(e.rms_ppm, rms_bound_ppm) << what;
  EXPECT_LT(e.max_ppm, max_bound_ppm) << what;
}

// ---- sphere: `sphere`, radius 50 mm, on 2.5 mm voxels (20 a radius) -----------------------------

constexpr double kSphereA = 50, kSphereH = 2.5;

double sphere_expected_ppm(const V& x, const V& b, double dchi) {
  const double r = x.norm();
  if (r < kSphereA) return 0;
  const double c = b.dot(x) / r;
  return dchi / 3 * std::pow(kSphereA / r, 3) * (3 * c * c - 1);
}

// r ≤ 1.5a, without ±2 grid steps about the surface.
bool sphere_region(const V& x) {
  const double r = x.norm();
  return r <= 1.5 * kSphereA && std::abs(r - kSphereA) > 2 * kSphereH;
}

Errors sphere_errors(const std::string& tag, int n, const V& b) {
  const V u = b.normalized();
  const double dchi = delta_chi_ppm("sphere");
  const auto img = field_map(tag, "sphere", {n, n, n}, kSphereH, u);
  return compare(img, sphere_region, [&](const V& x) { return sphere_expected_ppm(x, u, dchi); });
}

// Least-squares fit of y = A·(a/r)³(3cos²θ − 1)·[r > a] + B·[r < a] + C over the comparison
// region: A is the dipole amplitude (Δχ/3 analytically; 2A the field at the pole) and B the level
// inside against the far field (0 analytically: the Lorentz term cancels the sphere's own field).
struct SphereFit {
  double amplitude_ppm = 0, inside_ppm = 0;
};

SphereFit fit_sphere(const pmc::recon::Image3& img, const V& b) {
  Eigen::Matrix3d n = Eigen::Matrix3d::Zero();
  Eigen::Vector3d rhs = Eigen::Vector3d::Zero();
  for (int k = 0; k < img.n[2]; ++k)
    for (int j = 0; j < img.n[1]; ++j)
      for (int i = 0; i < img.n[0]; ++i) {
        const V x = img.position_mm(i, j, k);
        if (!sphere_region(x)) continue;
        const double inside = x.norm() < kSphereA ? 1 : 0;
        const V g(sphere_expected_ppm(x, b, 3.0), inside, 1);  // the shape with Δχ/3 = 1
        n += g * g.transpose();
        rhs += g * (double(img.at(i, j, k)) / kHzPerPpm);
      }
  const V p = n.ldlt().solve(rhs);
  return {p[0], p[1]};
}

TEST(Susceptibility, TissueInAirScale) {
  // Tissue (water, −9.05 ppm) in air (+0.36 ppm): Δχ = −9.41 ppm; at a sphere's pole the field is
  // 2Δχ/3 = −6.27 ppm, −801 Hz at 3 T. Measured: 2A and B of the fit to the map.
  const double dchi = delta_chi_ppm("sphere");
  EXPECT_NEAR(dchi, -9.41, 1e-9);
  const double pole = sphere_expected_ppm(V(0, 0, kSphereA), V::UnitZ(), dchi);
  EXPECT_NEAR(pole, -6.273, 1e-3);
  EXPECT_NEAR(pole * kHzPerPpm, -801.3, 0.1);
  const auto img = field_map("scale", "sphere", {64, 64, 64}, kSphereH, V::UnitZ());
  ASSERT_FALSE(img.data.empty());
  const SphereFit fit = fit_sphere(img, V::UnitZ());
  const double measured = 2 * fit.amplitude_ppm;
  const double pole_bound = 0.3;
  // B is zero up to float rounding whatever the grid: the Lorentz-corrected kernel is trace-free
  // (the fields for B0 along x, y and z sum to zero), and the centre-sampled sphere and both parts
  // of the region are symmetric under the cube's rotations, so each part averages to zero. The
  // bound sits above the rounding; the 1/3 is what B tests (without it, B = −2Δχ/3).
  const double inside_bound = 1e-4;
  std::printf(
      "sphere pole field: measured %.4f ppm (%.1f Hz), analytic %.4f ppm (%.1f Hz) at 3 T: error "
      "%.4f ppm (%.2f Hz); bound %.2f ppm (%.1f Hz)\n",
      measured, measured * kHzPerPpm, pole, pole * kHzPerPpm, measured - pole,
      (measured - pole) * kHzPerPpm, pole_bound, pole_bound * kHzPerPpm);
  std::printf(
      "sphere inside against the far field: measured %.3g ppm (%.3g Hz), analytic 0; bound %.3g "
      "ppm (%.3g Hz)\n",
      fit.inside_ppm, fit.inside_ppm * kHzPerPpm, inside_bound, inside_bound * kHzPerPpm);
  EXPECT_NEAR(measured, pole, pole_bound);
  EXPECT_NEAR(fit.inside_ppm, 0.0, inside_bound);
}

TEST(Susceptibility, SphereB0AlongZ) {
  report("sphere, B0 along z", sphere_errors("sphere_z", 64, V::UnitZ()), 0.05, 0.35);
}

TEST(Susceptibility, SphereB0AlongX) {
  report("sphere, B0 along x", sphere_errors("sphere_x", 64, V::UnitX()), 0.05, 0.35);
}

TEST(Susceptibility, SphereB0Oblique) {
  // Off the grid axes the staircase surface of the centre-sampled sphere errs ~2.5× more.
  report("sphere, B0 along (1, -2, 2)/3", sphere_errors("sphere_oblique", 64, V(1, -2, 2)), 0.12,
         0.9);
}

// ---- infinite cylinder: `rod`, radius 20 mm along x, on 1 mm voxels (20 a radius) --------------
// The field does not change along the rod's axis, so 8 voxels along it suffice (the rod runs
// through the padded box: the periodic transform sees it infinite).

constexpr double kRodA = 20, kRodH = 1;

double rod_expected_ppm(const V& x, const V& b, double dchi) {
  const V axis = V::UnitX();
  const double cos_t = b.dot(axis), sin2_t = 1 - cos_t * cos_t;
  const V rho = x - x.dot(axis) * axis;
  const double r = rho.norm();
  if (r < kRodA) return dchi / 6 * (3 * cos_t * cos_t - 1);
  if (sin2_t < 1e-24) return 0;
  const V b_perp = (b - cos_t * axis).normalized();  // φ = 0 along B0's transverse projection
  const double cos_phi = b_perp.dot(rho) / r;
  return dchi / 2 * sin2_t * (kRodA / r) * (kRodA / r) * (2 * cos_phi * cos_phi - 1);
}

bool rod_region(const V& x) {
  const double r = std::hypot(x.y(), x.z());
  return r <= 1.5 * kRodA && std::abs(r - kRodA) > 2 * kRodH;
}

Errors rod_errors(const std::string& tag, int n, const V& b) {
  const V u = b.normalized();
  const double dchi = delta_chi_ppm("rod");
  const auto img = field_map(tag, "rod", {8, n, n}, kRodH, u);
  return compare(img, rod_region, [&](const V& x) { return rod_expected_ppm(x, u, dchi); });
}

V oblique_b(double theta_deg, double psi_deg) {  // θ from the rod's axis x, ψ about it from y
  const double t = theta_deg * kPi / 180, p = psi_deg * kPi / 180;
  return {std::cos(t), std::sin(t) * std::cos(p), std::sin(t) * std::sin(p)};
}

TEST(Susceptibility, CylinderInsideIsAThirdAtZeroAndMinusASixthAtNinetyDegrees) {
  // The closed forms the comparisons use, at the two angles quoted for an infinite cylinder.
  const double dchi = -9.41;
  EXPECT_NEAR(rod_expected_ppm(V::Zero(), V::UnitX(), dchi), dchi / 3, 1e-12);
  EXPECT_NEAR(rod_expected_ppm(V::Zero(), V::UnitZ(), dchi), -dchi / 6, 1e-12);
  EXPECT_EQ(rod_expected_ppm(V(0, 25, 0), V::UnitX(), dchi), 0.0);
  // 90°: Δχ/2 on B0's projection at the surface, −Δχ/2 across it.
  EXPECT_NEAR(rod_expected_ppm(V(0, 0, kRodA + 1e-9), V::UnitZ(), dchi), dchi / 2, 1e-6);
  EXPECT_NEAR(rod_expected_ppm(V(0, kRodA + 1e-9, 0), V::UnitZ(), dchi), -dchi / 2, 1e-6);
}

TEST(Susceptibility, CylinderB0AlongTheAxis) {
  // Exact up to float rounding: along the axis the kernel is 1/3 at every k of the cross-section.
  report("cylinder, B0 at 0 deg", rod_errors("rod_0", 128, oblique_b(0, 0)), 1e-4, 1e-4);
}

TEST(Susceptibility, CylinderB0Perpendicular) {
  report("cylinder, B0 at 90 deg", rod_errors("rod_90", 128, oblique_b(90, 90)), 0.07, 0.45);
}

TEST(Susceptibility, CylinderB0Oblique) {
  report("cylinder, B0 at 35 deg (projection 60 deg from y)",
         rod_errors("rod_35", 128, oblique_b(35, 60)), 0.05, 0.3);
}

// ---- padding: the periodic images ---------------------------------------------------------------

TEST(Susceptibility, ErrorAgainstPadding) {
  // The engine pads the grid 1.5× per axis, so the periodic box is L = 1.5·n·h. The object's images
  // add ~(Δχ/3)(a/L)³ (sphere) and ~(Δχ/2)(a/L)² (cylinder) of field variation over the region;
  // their constant goes with k = 0. The error falls with L to the floor of the staircase surface.
  // The sphere on 5 mm voxels here (10 a radius, a higher floor) keeps the largest box cheap.
  const auto sweep = [](const char* what, const std::vector<int>& ns, double h, double a,
                        const std::function<Errors(int)>& errors) {
    double first_rms = -1, last_rms = -1;
    for (int n : ns) {
      const Errors e = errors(n);
      const double L = 1.5 * n * h;
      std::printf(
          "padding: %s, n = %d, L = %.0f mm, a/L = %.3f: RMS %.4f ppm (%.2f Hz), max %.4f "
          "ppm (%.2f Hz)\n",
          what, n, L, a / L, e.rms_ppm, e.rms_ppm * kHzPerPpm, e.max_ppm, e.max_ppm * kHzPerPpm);
      if (first_rms < 0) first_rms = e.rms_ppm;
      last_rms = e.rms_ppm;
    }
    EXPECT_LT(last_rms, first_rms) << what;
  };
  sweep("sphere (h = 5 mm)", {32, 48, 64}, 5, kSphereA, [](int n) {
    const V b = V::UnitZ();
    const double dchi = delta_chi_ppm("sphere");
    const auto img = field_map("pad_sphere_" + std::to_string(n), "sphere", {n, n, n}, 5, b);
    return compare(
        img,
        [](const V& x) {
          const double r = x.norm();
          return r <= 1.5 * kSphereA && std::abs(r - kSphereA) > 2 * 5.0;
        },
        [&](const V& x) { return sphere_expected_ppm(x, b, dchi); });
  });
  sweep("cylinder at 90 deg (h = 1 mm)", {64, 96, 128}, kRodH, kRodA,
        [](int n) { return rod_errors("pad_rod_" + std::to_string(n), n, V::UnitZ()); });
}

}  // namespace
