#pragma once
// Continuous phantom descriptions: tissues + primitives. Frames: every position here is in the
// OBJECT frame O, millimetres. k (spatial frequency) is in cycles/mm, also object frame.
// Convention: FT(k) = ∫ f(x) exp(-i 2π k·x) dx  (dx in mm³).
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <complex>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "pmc/phantoms/grid.hpp"

namespace pmc::phantoms {

struct Tissue {
  std::string name;
  double pd = 0;     // proton density, relative (flesh ≈ 0.9)
  double t1_ms = 0;  // at 3 T
  double t2star_ms = 0;
  double chi_ppm = 0;  // volume susceptibility, SI ppm (air ≈ +0.36, water ≈ -9.05)
};

enum class ShapeKind { kEllipsoid, kCylinder, kBox };

// A solid primitive: the unit shape (unit ball; cylinder of radius 1 and half-height 1 along its
// local z; cube [-1,1]^3) scaled by semi_axes_mm, rotated by R_object_from_local and moved to
// centre_mm:  x_O = centre_mm + R_object_from_local * diag(semi_axes_mm) * u.
struct Primitive {
  ShapeKind kind = ShapeKind::kEllipsoid;
  Eigen::Vector3d centre_mm = Eigen::Vector3d::Zero();
  Eigen::Vector3d semi_axes_mm = Eigen::Vector3d::Ones();
  Eigen::Matrix3d R_object_from_local = Eigen::Matrix3d::Identity();
  int tissue = 0;        // label set by this primitive (painter's order: later wins)
  double amplitude = 0;  // additive value for additive phantoms (Shepp–Logan style); see Phantom

  bool contains(const Eigen::Vector3d& x_mm) const;
  // Analytic FT of the indicator function, stable near k = 0 (series for small arguments).
  std::complex<double> fourier(const Eigen::Vector3d& k_per_mm) const;
  double volume_mm3() const;
  // Tight axis-aligned object-frame box around the primitive.
  Eigen::AlignedBox3d bounds_mm() const;
};

class Phantom {
 public:
  std::string name;
  std::vector<Tissue> tissues;  // index = label; label 0 is the background (air)
  std::vector<Primitive> primitives;
  // Additive phantoms (sphere, ellipsoids, cylinder, rod, Shepp–Logan):
  // value(x) = Σ amplitude_i·1_i(x), and the analytic FT is exact. Painter phantoms (pineapple):
  // label(x) = last primitive containing x.
  bool additive = false;
  // Optional multiplicative PD texture (e.g. the pineapple's radial fibres), 1 where absent.
  std::function<double(const Eigen::Vector3d&)> pd_texture;
  int texture_tissue = -1;  // label the texture multiplies (-1: every label)

  int label_at(const Eigen::Vector3d& x_mm) const;
  // Per-tissue value (e.g. signal per tissue) at x, with texture applied when with_texture.
  // Additive phantoms: Σ amplitude_i · values[tissue_i] over the primitives containing x.
  double value_at(const Eigen::Vector3d& x_mm, const std::vector<double>& tissue_values,
                  bool with_texture = true) const;
  // Analytic FT of value_at (additive phantoms only; throws pmc::Error otherwise).
  std::complex<double> fourier(const Eigen::Vector3d& k_per_mm,
                               const std::vector<double>& tissue_values) const;
  // Axis-aligned object-frame bounding box of everything non-background.
  Eigen::AlignedBox3d bounds_mm() const;
  int label_of(const std::string& tissue_name) const;  // -1 if absent
};

// The phantom moved rigidly: x' = A·x + t for every primitive (exact, so an additive phantom's
// FT stays analytic) and the texture follows the object. Useful as the "analytically rotated
// phantom" reference: a pose (A, c, d) is transformed(p, A, (I − A)c + d).
Phantom transformed(const Phantom& p, const Eigen::Matrix3d& A, const Eigen::Vector3d& t_mm);

// Built-in phantoms: "pineapple", "sphere", "ellipsoids", "cylinder", "rod", "shepp-logan".
// Throws pmc::Error (bad input) naming the unknown name and the known ones.
Phantom make_phantom(const std::string& name);
std::vector<std::string> phantom_names();

// Rasterise value_at onto grid (whose positions are in the object frame), averaging
// supersample^3 sub-samples per voxel (partial volume). Multithreaded. Returns grid.size() floats.
std::vector<float> rasterize(const Phantom& p, const Grid3& grid,
                             const std::vector<double>& tissue_values, int supersample = 4,
                             bool with_texture = true);
// Per voxel, the two tissues whose values make up most of rasterize()'s value (same sub-samples,
// texture and painter or additive rule) and the first one's part of the whole value (clamped to
// [0, 1]; 1 for a voxel of one tissue, whose two entries are then equal).
struct TissueShares {
  std::array<std::uint16_t, 2> tissue{};
  float first_share = 1.0f;
};
std::vector<TissueShares> rasterize_shares(const Phantom& p, const Grid3& grid,
                                           const std::vector<double>& tissue_values,
                                           int supersample = 4, bool with_texture = true);
// Dominant label per voxel (centre sample), for label maps.
std::vector<int> rasterize_labels(const Phantom& p, const Grid3& grid);

enum class TissueProperty { kPd, kT1, kT2star, kChi };
// Per-tissue property table (index = label), e.g. for rasterize(p, g, tissue_property(p, kT1)).
std::vector<double> tissue_property(const Phantom& p, TissueProperty what);
// Property map by label lookup, partial-volume averaged over supersample^3 sub-samples, no texture.
// Unlike rasterize(), additive phantoms are mapped through their labels (the last primitive
// containing the point), so T1/T2*/chi maps stay physical where additive amplitudes overlap.
std::vector<float> rasterize_property(const Phantom& p, const Grid3& grid, TissueProperty what,
                                      int supersample = 2);

}  // namespace pmc::phantoms
