// CPU of the engine's raster stage (fine object + coil table + physics, seqsim::scan_object — what
// simulate_shared runs as "raster+maps") on Fig 8's common fine grid, built (cache miss) and then
// reused (hit) through an ObjectCache. No physics beyond the raster stage.
//   build/release/bench/bench_seqsim_object_cache [PROTOCOL=fig8] [THREADS=2]
#include <time.h>

#include <chrono>
#include <cstdio>
#include <string>

#include "pmc/phantoms/motion.hpp"
#include "pmc/seqsim/object_cache.hpp"
#include "pmc/seqsim/orientation.hpp"
#include "pmc/seqsim/protocol.hpp"

using namespace pmc;

namespace {

double cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

// Fig 8 test k's motion, or (held) its first pose held still, about the motion's centre:
// reproduce's initial scan (cli/experiments/experiment.cpp, held_pose).
seqsim::ScanPlan plan_of(const seqsim::Protocol& p, int test, bool held,
                         const std::string& correction) {
  phantoms::Trajectory motion =
      phantoms::make_scenario("fig8-test" + std::to_string(test), p.scan_duration_s(), 1);
  if (held)
    motion = phantoms::Trajectory({phantoms::PoseSample{0.0, motion.at(0.0)}}, motion.centre_mm());
  auto source =
      seqsim::make_orientation_source(correction, motion, seqsim::tr_timing(p, 0).t_echo_s);
  return seqsim::plan_scan(p, motion, *source);
}

double object_mib(const seqsim::FineObject& o) {
  double b = double(o.m0.size()) * 4 + double(o.label.size()) * 2 + double(o.active.size()) * 4;
  for (const auto& d : o.dipole_ppm) b += double(d.size()) * 4;
  return b / (1 << 20);
}

}  // namespace

int main(int argc, char** argv) {
  const seqsim::Protocol p = seqsim::resolve_protocol(argc > 1 ? argv[1] : "fig8");
  seqsim::EngineOptions o;  // production defaults: all effects, 8 coils, 4 mm coil table
  o.resources.threads = argc > 2 ? std::stoi(argv[2]) : 2;
  const phantoms::Phantom ph = phantoms::make_phantom("pineapple");
  const auto scanner = phantoms::ScannerGeometry::defaults(o.physics.n_coils);
  // reproduce's common grid: test 0's initial scan and the five tests' corrected scans together
  // (corrected by the truth here: their k extent is the tracker-corrected scans' within the grid
  // step).
  std::vector<seqsim::ScanPlan> plans{plan_of(p, 0, true, "none")};
  for (int k = 0; k < 5; ++k) plans.push_back(plan_of(p, k, false, "truth"));
  std::vector<const seqsim::ScanPlan*> ptrs;
  for (const auto& pl : plans) ptrs.push_back(&pl);
  o.accuracy.fine_grid = seqsim::common_grid(ptrs, ph, scanner, o).grid;
  o.resources.object_cache = std::make_shared<seqsim::ObjectCache>();
  const auto& n = o.accuracy.fine_grid->n;
  std::printf("protocol %s, fine grid %dx%dx%d, effects %s, %d coils, threads %d\n", p.name.c_str(),
              n[0], n[1], n[2], o.physics.effects.str().c_str(), o.physics.n_coils,
              o.resources.threads);
  for (int run = 0; run < 3; ++run) {
    const seqsim::ScanPlan& plan = plans[size_t(run)];  // other motions: other first poses
    const double c0 = cpu_s();
    const auto w0 = std::chrono::steady_clock::now();
    const seqsim::ScanObject s =
        seqsim::scan_object(plan, ph, scanner, o, *o.accuracy.fine_grid, o.physics.n_coils, true);
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
    std::printf(
        "scan %d: %s, raster stage CPU %.3f s, wall %.3f s (object %.0f MiB, %zu active voxels, "
        "df_ref %.3f Hz)\n",
        run, s.reused ? "hit " : "miss", cpu_s() - c0, wall, object_mib(*s.object),
        s.object->active.size(), s.physics.df_ref_hz());
  }
  // A miss's parts: the raster (object) and the coil table.
  const double c0 = cpu_s();
  const seqsim::FineObject obj = seqsim::build_fine_object(plans[0], ph, o, *o.accuracy.fine_grid);
  const double c1 = cpu_s();
  const auto table =
      seqsim::make_coil_table(obj.grid, scanner, o.physics.effects, o.physics.n_coils,
                              plans[0].centre_mm, o.accuracy.coil_table_mm, o.resources.threads);
  std::printf("miss parts: build_fine_object CPU %.3f s, make_coil_table CPU %.3f s\n", c1 - c0,
              cpu_s() - c1);
  return 0;
}
