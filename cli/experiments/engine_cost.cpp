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
  e.channels = seqsim::simulated_channels(o);  // the engine's rules and limits (core/limits.hpp)
  e.segments = seqsim::simulated_segments(o);
  const std::vector<const seqsim::ScanPlan*> grid_plans{grid_plan ? grid_plan : &plan};
  const phantoms::Grid3 grid = seqsim::fine_grid_for(grid_plans, phantom, scanner, o);
  e.pose_baked = seqsim::bakes_static_pose(grid_plans, phantom, scanner, o);
  e.fine_n = grid.n;
  e.oversampled_n =
      seqsim::Nufft3::oversampled_size(grid.n, o.sigma, o.kernel_width, o.fft_table.get());
  // seqsim's own chunk_layout: coils (or, when one coil does not fit, groups of a coil's segments)
  // per chunk.
  const seqsim::ChunkLayout lay = seqsim::chunk_layout(grid.n, o, e.channels, e.segments);
  e.per_chunk = lay.coils_per_chunk;
  e.segments_per_chunk = lay.segments_per_chunk;
  e.n_chunks = lay.n_chunks();
  const seqsim::TimeNodeSummary nodes = seqsim::time_node_summary(plan, o);
  e.nodes = int(nodes.lines.size());
  e.gathered = nodes.gathered_lines;
  e.gathered_along_x = nodes.gathered_along_x;
  e.separable = seqsim::takes_separable_path(grid_plans, phantom, scanner, o);
  e.y_slots = nodes.phase_slots;
  return e;
}

CostEstimate estimate_cost(const EnginePlan& p, const CostModel& m) {
  CostEstimate c;
  if (p.separable) {  // seqsim/src/separable.hpp: no oversampled grid, no coil chunks
    const double bases = double(p.channels) * p.segments;
    c.raster_s = m.raster_s_per_voxel * p.fine_voxels();
    c.fft_fill_s = m.sep_weights_s_per_voxel * p.fine_voxels() * p.nodes +
                   m.sep_y_s_per_point * p.fine_voxels() * bases * p.nodes +
                   m.sep_slot_s_per_column * double(p.y_slots) * p.fine_n[0] * p.fine_n[2] * bases;
    c.per_node_s = c.fft_fill_s / p.nodes;
    c.gather_s = m.sep_x_s_per_sample * p.gathered_lines() * p.samples * p.channels;
    c.other_s = m.recon_s_per_sample * double(p.lines) * p.samples * p.channels;
    return c;
  }
  const double slots = double(p.n_chunks) * p.per_chunk *
                       p.segments_per_chunk;  // idle slots of a last chunk still cost
  c.raster_s = m.raster_s_per_voxel * p.fine_voxels();
  const double slot_points = slots * p.oversampled_points();
  c.fft_fill_s = slot_points * (m.fft_fill_s_per_point * p.nodes + m.fft_rows_s_per_point);
  c.per_node_s = c.fft_fill_s / p.nodes;
  const double along_x = double(p.gathered_along_x);  // a subset of the gathered lines
  const int groups = (p.channels + p.per_chunk - 1) / p.per_chunk;
  const double per_call = m.gather_s_per_call + m.gather_s_per_call_coil * p.per_chunk;
  c.gather_s = per_call * groups * p.samples *
               (p.gathered_lines() - along_x + m.gather_along_x_factor * along_x);
  const double grid_gib = p.grid_gib();
  c.other_s = m.first_touch_s_per_gib * grid_gib +
              m.recon_s_per_sample * double(p.lines) * p.samples * p.channels;
  return c;
}

std::string grid_text(const std::array<int, 3>& n) {
  return std::to_string(n[0]) + "x" + std::to_string(n[1]) + "x" + std::to_string(n[2]);
}

}  // namespace pmc::experiments
