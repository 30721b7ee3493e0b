#pragma once
// A small protocol and the direct-summation reference (exact pose per line, exact time per
// sample, exact coil fields) on the production path's own fine object.
#include <gtest/gtest.h>

#include <complex>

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

// Engine options of the small cases: these effects, `coils` channels, fine spacing capped at 4 mm.
inline EngineOptions small_case(const char* effects, int coils) {
  EngineOptions o;
  o.physics.effects = Effects::parse(effects);
  o.physics.n_coils = coils;
  o.accuracy.max_spacing_mm = 4;
  return o;
}

// tiny() swept 0 → `deg` about `axis` (scanner frame, pivot (3, −4, 2) mm) with a drift of
// `d_mm_per_deg` per degree turned, a new pose every line; `corrected`: G = A (A(t0) = I).
inline ScanPlan oblique_sweep(double deg, const Eigen::Vector3d& axis,
                              const Eigen::Vector3d& d_mm_per_deg, bool corrected) {
  ScanPlan plan = plan_fixed(tiny(), {}, Eigen::Matrix3d::Identity(), Eigen::Vector3d(3, -4, 2));
  const double n = double(plan.lines.size());
  for (auto& l : plan.lines) {
    const double a = deg * M_PI / 180 * l.tr / n;
    l.pose.q_scanner_from_object = Eigen::Quaterniond(Eigen::AngleAxisd(a, axis));
    l.pose.d_mm = d_mm_per_deg * (a * 180 / M_PI);
    if (corrected) l.G = l.pose.q_scanner_from_object.toRotationMatrix();
  }
  return plan;
}

// Direct summation on the fine object of `plan` as given (its object frame).
inline KSpace direct_in_object_frame(const ScanPlan& plan, const phantoms::Phantom& ph,
                                     const EngineOptions& o) {
  const auto scanner = phantoms::ScannerGeometry::defaults(8);
  FineObject obj = build_fine_object(plan, ph, o, choose_fine_grid(plan, ph, o));
  const int channels = o.physics.effects.coils ? o.physics.n_coils : 1;
  VoxelPhysics exact(obj, ph, scanner, plan.protocol, o.physics.effects, channels, plan.centre_mm,
                     0.0, 2);
  obj.df_ref_hz = mean_object_field_hz(obj, exact.frame(plan.lines.front().pose).b_object,
                                       scanner.larmor_hz_per_ppm());
  return simulate_direct(plan, exact, 2);
}

// Direct summation in the frame the engine discretises the plan in: the object frame, or the first
// pose's (docs/engine.md), written out here from its definition — the phantom rotated about the
// centre by the first rotation R0, every line's rotation A·R0ᵀ.
inline KSpace direct_reference(const ScanPlan& plan, const phantoms::Phantom& ph,
                               const EngineOptions& o) {
  if (!make_engine_plan({&plan}, ph, phantoms::ScannerGeometry::defaults(8), o).first_pose_frame)
    return direct_in_object_frame(plan, ph, o);
  const Eigen::Quaterniond r0 = plan.lines.front().pose.q_scanner_from_object.normalized();
  const Eigen::Matrix3d R0 = r0.toRotationMatrix();
  ScanPlan rotated = plan;
  for (auto& l : rotated.lines)
    l.pose.q_scanner_from_object = l.pose.q_scanner_from_object.normalized() * r0.conjugate();
  return direct_in_object_frame(
      rotated, phantoms::transformed(ph, R0, plan.centre_mm - R0 * plan.centre_mm), o);
}

// A cancelled run against the full one: its complete lines bit for bit, zeros after them.
inline void expect_complete_lines_of(const KSpace& part, const KSpace& full) {
  const size_t done = size_t(part.n_lines_complete) * size_t(part.n_coils) * size_t(part.n_samples);
  for (size_t i = 0; i < part.data.size(); ++i) {
    if (i < done) {
      ASSERT_EQ(part.data[i], full.data[i]) << "sample " << i;
    } else {
      ASSERT_EQ(part.data[i], std::complex<float>()) << "sample " << i;
    }
  }
}

inline Err versus(const KSpace& ref, const ScanPlan& plan, const phantoms::Phantom& ph,
                  const EngineOptions& o) {
  return rel_error(simulate(plan, ph, phantoms::ScannerGeometry::defaults(8), o).data, ref.data);
}

}  // namespace seqsim_test
