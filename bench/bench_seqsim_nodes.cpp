// Time-node counts of whole scans (no physics): the pose rule against the earlier time rule, at the
// production defaults and at the reproduce settings (cli/experiments/reproduce_util.cpp).
//   build/release/bench/bench_seqsim_nodes PROTOCOL MOTION [CORRECTION] ...  (motion: scenario
//   name)
#include <cstdio>
#include <string>

#include "pmc/phantoms/motion.hpp"
#include "pmc/seqsim/engine.hpp"
#include "pmc/seqsim/protocol.hpp"

using namespace pmc;

namespace {

int count(const seqsim::ScanPlan& plan, double spacing_deg, double spacing_mm, double tol_deg,
          double tol_mm, seqsim::NodeInterpolation how) {
  seqsim::EngineOptions o;
  o.accuracy.node_rotation_deg = spacing_deg;
  o.accuracy.node_translation_mm = spacing_mm;
  o.accuracy.node_tolerance_deg = tol_deg;
  o.accuracy.node_tolerance_mm = tol_mm;
  o.accuracy.node_interpolation = how;
  // The pose's nodes (coils: no slab frame, no spin history), on any phantom.
  o.physics.effects = seqsim::Effects::parse("coils");
  static const phantoms::Phantom ph = phantoms::make_phantom("sphere");
  static const phantoms::ScannerGeometry scanner = phantoms::ScannerGeometry::defaults(8);
  return seqsim::make_engine_plan({&plan}, ph, scanner, o).nodes();
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: bench_seqsim_nodes PROTOCOL MOTION [CORRECTION]\n");
    return 2;
  }
  const seqsim::Protocol p = seqsim::resolve_protocol(argv[1]);
  const phantoms::Trajectory motion = phantoms::make_scenario(argv[2], p.scan_duration_s(), 1);
  const std::string correction = argc > 3 ? argv[3] : "truth";
  auto source =
      seqsim::make_orientation_source(correction, motion, seqsim::tr_timing(p, 0).t_echo_s);
  const seqsim::ScanPlan plan = seqsim::plan_scan(p, motion, *source);
  const seqsim::EngineOptions d;
  using seqsim::NodeInterpolation;
  std::printf(
      "%s %s %s: nodes time/pose rule: defaults (%.1f deg/%.2f mm, tol %.2f deg/%.3f mm) %d/%d; "
      "reproduce (4 deg/1.6 mm, tol 0.4 deg/0.16 mm) %d/%d\n",
      argv[1], argv[2], correction.c_str(), d.accuracy.node_rotation_deg,
      d.accuracy.node_translation_mm, d.accuracy.node_tolerance_deg, d.accuracy.node_tolerance_mm,
      count(plan, d.accuracy.node_rotation_deg, d.accuracy.node_translation_mm,
            d.accuracy.node_tolerance_deg, d.accuracy.node_tolerance_mm, NodeInterpolation::time),
      count(plan, d.accuracy.node_rotation_deg, d.accuracy.node_translation_mm,
            d.accuracy.node_tolerance_deg, d.accuracy.node_tolerance_mm, NodeInterpolation::pose),
      count(plan, 4.0, 1.6, 0.4, 0.16, NodeInterpolation::time),
      count(plan, 4.0, 1.6, 0.4, 0.16, NodeInterpolation::pose));
  return 0;
}
