#pragma once
// The engine's physical effects, one unit each (docs/adding-an-effect.md). A unit is a struct that
//   - names itself (`name`, the word of --effects) and its switch in `Effects` (`flag`),
//   - says whether `all` turns it on (`in_all`),
//   - declares what its voxel factor depends on besides the voxel (`depends`, seqsim::Depends),
//     from which the engine places its time nodes, readout segments and plan parts,
//   - and gives its factor through one interface, three hooks of which it overrides those it needs:
//       steady(site)        its factor on the voxel's steady-state amplitude (real),
//       flip(site)          its factor on the voxel's flip (the transmit side; spin history reads
//                           it, and then the steady factors are not applied: the history carries
//                           them),
//       terms(site, out)    what it adds to the voxel's receive and encoding terms: off-resonance,
//                           decay along the readout, coil sensitivities, encoding displacement.
// VoxelPhysics::terms and flip_scale run every active unit's hooks in the order of `Units`; no
// other place in the engine combines effects. A unit without a voxel factor (noise: a k-space
// stage; spinhistory: the engine's history pass, spin_history.hpp) keeps the defaults.
#include <cmath>
#include <complex>
#include <cstdint>
#include <tuple>

#include "coil_maps.hpp"
#include "pmc/seqsim/fine_object.hpp"

namespace pmc::seqsim::detail {

// One voxel at one frame, as the units see it.
struct VoxelSite {
  const VoxelPhysics& physics;
  const VoxelTables& tables;
  std::uint32_t v;      // fine voxel
  std::uint16_t label;  // its tissue
  Eigen::Vector3d x_s;  // scanner position
  const PoseFrame& f;   // the frame (pose, B0 direction, slab normal)
  int c0 = 0, nc = 0;   // channels asked for (terms)
};

// The defaults: no factor. A unit that writes the coil vector says so (sets_coil): without one
// the vector is ones.
struct EffectUnit {
  static constexpr bool sets_coil = false;
  static double steady(const VoxelSite&) { return 1.0; }
  static double flip(const VoxelSite&) { return 1.0; }
  static void terms(const VoxelSite&, VoxelTerms&) {}
};

inline double ernst(double flip, double e1) {
  return std::sin(flip) * (1 - e1) / (1 - std::cos(flip) * e1);
}

// The slab profile averaged over the voxel's extent along the slab normal n (object frame).
inline double slab_profile(const VoxelSite& s) {
  const phantoms::Grid3& g = s.physics.object().grid;
  const Eigen::Vector3d& n = s.f.slab_normal_object;
  const double half =
      0.5 * (std::abs(n.x()) * g.spacing_mm.x() + std::abs(n.y()) * g.spacing_mm.y() +
             std::abs(n.z()) * g.spacing_mm.z());
  return slab_fraction(s.f.slab_normal_scanner.dot(s.x_s) - s.f.slab_offset_mm, half,
                       s.tables.slab_mm, s.tables.slab_edge_mm);
}

struct CoilsEffect : EffectUnit {
  static constexpr const char* name = "coils";
  static constexpr bool Effects::*flag = &Effects::coils;
  static constexpr bool in_all = true;
  static constexpr unsigned depends = kDependsPose;
  static constexpr bool sets_coil = true;
  static void terms(const VoxelSite& s, VoxelTerms& out) {
    if (s.tables.coil_maps && s.tables.coil_maps->lookup(s.x_s, s.c0, s.nc, out.coil.data()))
      return;
    for (int c = 0; c < s.nc; ++c)
      out.coil[size_t(c)] =
          std::complex<float>(s.tables.scanner->coil_sensitivity(s.c0 + c, s.x_s));
  }
};

struct B0Effect : EffectUnit {
  static constexpr const char* name = "b0";
  static constexpr bool Effects::*flag = &Effects::b0;
  static constexpr bool in_all = true;
  // The shim residual and the orientation of B0 in the object follow the pose; the phase grows
  // along the readout.
  static constexpr unsigned depends = kDependsPose | kDependsReadoutTime;
  static void terms(const VoxelSite& s, VoxelTerms& out) {
    const double ppm = dipole_field_ppm(s.physics.object().dipole_ppm, s.v, s.f.b_object);
    out.df_hz = float(double(out.df_hz) + s.tables.scanner->shim_residual_hz(s.x_s) +
                      s.tables.scanner->larmor_hz_per_ppm() * ppm - s.physics.df_ref_hz());
  }
};

struct B1Effect : EffectUnit {
  static constexpr const char* name = "b1";
  static constexpr bool Effects::*flag = &Effects::b1;
  static constexpr bool in_all = true;
  static constexpr unsigned depends = kDependsPose;
  static double flip(const VoxelSite& s) { return s.tables.scanner->b1_scale(s.x_s); }
  // The ratio of the tissue's spoiled-GRE signal at the local flip to the nominal one.
  static double steady(const VoxelSite& s) {
    const double e1 = s.tables.e1[s.label];
    if (!(e1 > 0)) return 1.0;
    return ernst(s.tables.flip_rad * flip(s), e1) / s.tables.ernst_nominal[s.label];
  }
};

struct SlabEffect : EffectUnit {
  static constexpr const char* name = "slab";
  static constexpr bool Effects::*flag = &Effects::slab;
  static constexpr bool in_all = true;
  // Its profile lies along n_S = G·ẑ: the pose and the gradient frame.
  static constexpr unsigned depends = kDependsPose | kDependsGradientFrame;
  static double flip(const VoxelSite& s) { return slab_profile(s); }
  static double steady(const VoxelSite& s) { return slab_profile(s); }
};

struct NoiseEffect : EffectUnit {  // the noise stage, after the weights (noise.hpp)
  static constexpr const char* name = "noise";
  static constexpr bool Effects::*flag = &Effects::noise;
  static constexpr bool in_all = true;
  static constexpr unsigned depends = 0;
};

struct T2starEffect : EffectUnit {
  static constexpr const char* name = "t2star";
  static constexpr bool Effects::*flag = &Effects::t2star;
  static constexpr bool in_all = true;
  static constexpr unsigned depends = kDependsReadoutTime;
  static void terms(const VoxelSite& s, VoxelTerms& out) {
    out.decay_per_s = float(s.tables.r2s[s.label]);
  }
};

struct GradnlEffect : EffectUnit {  // the encoding displacement; the apparent object per node
  static constexpr const char* name = "gradnl";
  static constexpr bool Effects::*flag = &Effects::gradnl;
  static constexpr bool in_all = false;  // opt-in: all,gradnl
  static constexpr unsigned depends = kDependsPose;
  static void terms(const VoxelSite& s, VoxelTerms& out) {
    out.gradnl_mm = s.tables.scanner->gradnl_displacement_mm(s.x_s);
  }
};

struct SpinHistoryEffect : EffectUnit {  // the history pass (spin_history.hpp) reads flip()
  static constexpr const char* name = "spinhistory";
  static constexpr bool Effects::*flag = &Effects::spinhistory;
  static constexpr bool in_all = true;
  static constexpr unsigned depends = kDependsHistory;
};

// Every effect, in the order of --effects' word list and of the hooks' evaluation.
using Units = std::tuple<CoilsEffect, B0Effect, B1Effect, SlabEffect, NoiseEffect, T2starEffect,
                         GradnlEffect, SpinHistoryEffect>;

// fn(unit) for each unit type in turn (fn takes the unit by value: a tag).
template <class Fn>
constexpr void for_each_unit(Fn&& fn) {
  std::apply([&](auto... u) { (fn(u), ...); }, Units{});
}

}  // namespace pmc::seqsim::detail
