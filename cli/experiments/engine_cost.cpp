#include "engine_cost.hpp"

#include <algorithm>

#include "pmc/seqsim/fine_object.hpp"
#include "pmc/seqsim/nufft.hpp"

namespace pmc::experiments {

EnginePlan plan_engine(const seqsim::ScanPlan& plan, const phantoms::Phantom& phantom,
                       const phantoms::ScannerGeometry& scanner, const seqsim::EngineOptions& o,
                       const seqsim::ScanPlan* grid_plan) {
  EnginePlan e;
  e.lines = int(plan.lines.size());
  e.samples = plan.protocol.n_readout();
  e.channels = o.effects.coils ? o.n_coils : 1;
  e.segments = (o.effects.b0 || o.effects.t2star) ? o.readout_segments : 1;
  const phantoms::Grid3 grid = seqsim::fine_grid_for({grid_plan ? grid_plan : &plan}, phantom, scanner, o);
  e.fine_n = grid.n;
  e.oversampled_n = seqsim::Nufft3::oversampled_size(grid.n, o.sigma, o.kernel_width);
  // As seqsim's chunk_layout: coils per chunk so that one chunk's grids fit the memory budget.
  const double basis_bytes = 8.0 * e.oversampled_points();
  e.per_chunk = std::clamp(int(o.grid_memory_gib * double(1ull << 30) / (basis_bytes * e.segments)), 1,
                           std::min(e.channels, 32));
  e.n_chunks = (e.channels + e.per_chunk - 1) / e.per_chunk;
  e.nodes = int(seqsim::time_node_lines(plan, o).size());
  return e;
}

CostEstimate estimate_cost(const EnginePlan& p, const CostModel& m) {
  CostEstimate c;
  const double slots = double(p.n_chunks) * p.per_chunk * p.segments;  // idle slots of the last chunk still cost
  c.raster_s = m.raster_s_per_voxel * p.fine_voxels();
  const double slot_points = slots * p.oversampled_points();
  c.fft_fill_s = slot_points * (m.fft_fill_s_per_point * p.nodes + m.fft_s_per_point_line * p.gathered_lines());
  c.per_node_s = c.fft_fill_s / p.nodes;
  c.gather_s = m.gather_s_per_sample * p.gathered_lines() * p.samples * p.channels;
  const double grid_gib = 8.0 * double(p.per_chunk) * p.segments * p.oversampled_points() / double(1ull << 30);
  c.other_s = m.first_touch_s_per_gib * grid_gib + m.recon_s_per_sample * double(p.lines) * p.samples * p.channels;
  return c;
}

std::string grid_text(const std::array<int, 3>& n) {
  return std::to_string(n[0]) + "x" + std::to_string(n[1]) + "x" + std::to_string(n[2]);
}

}  // namespace pmc::experiments
