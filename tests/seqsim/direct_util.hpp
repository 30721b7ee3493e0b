#pragma once
// A small protocol and the direct-summation reference (exact pose per line, exact time per
// sample, exact coil fields) on the production path's own fine object.
#include "pmc/phantoms/phantom.hpp"
#include "pmc/seqsim/fine_object.hpp"
#include "test_util.hpp"

namespace seqsim_test {
using namespace pmc;
using namespace pmc::seqsim;

inline pmc::seqsim::Protocol tiny() {
  Protocol p = preset_protocol("quick");
  p.matrix = {24, 16, 6};
  p.voxel_mm = {8, 10, 21.34};  // FOV 192 × 160 × 128
  p.validate("test");
  return p;
}

inline KSpace direct_reference(const ScanPlan& plan, const phantoms::Phantom& ph, const EngineOptions& o) {
  const auto scanner = phantoms::ScannerGeometry::defaults(8);
  FineObject obj = build_fine_object(plan, ph, o, choose_fine_grid(plan, ph, o));
  const int channels = o.effects.coils ? o.n_coils : 1;
  VoxelPhysics exact(obj, ph, scanner, plan.protocol, o.effects, channels, plan.centre_mm, 0.0, 2);
  obj.df_ref_hz = mean_object_field_hz(obj, exact.frame(plan.lines.front().pose).b_object, scanner.larmor_hz_per_ppm());
  return simulate_direct(plan, exact, 2);
}

inline Err versus(const KSpace& ref, const ScanPlan& plan, const phantoms::Phantom& ph, const EngineOptions& o) {
  return rel_error(simulate(plan, ph, phantoms::ScannerGeometry::defaults(8), o).data, ref.data);
}


}  // namespace seqsim_test
