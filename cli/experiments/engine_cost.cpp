#include "engine_cost.hpp"

#include <algorithm>

namespace pmc::experiments {

namespace {
double history_cost(const EnginePlan& p, const CostModel& m) {
  if (!p.history) return 0;
  return p.fine_voxels() * (m.history_place_s_per_voxel + m.history_s_per_voxel_node * p.nodes());
}
}  // namespace

CostEstimate estimate_cost(const EnginePlan& p, const CostModel& m) {
  CostEstimate c;
  if (!p.parts.empty()) {
    for (const EnginePlan& part : p.parts) {
      const CostEstimate each = estimate_cost(part, m);
      c.fft_fill_s += each.fft_fill_s;
      c.history_s += each.history_s;  // each part runs its own history
    }
    const CostEstimate first = estimate_cost(p.parts.front(), m);
    c.raster_s = first.raster_s, c.gather_s = first.gather_s, c.other_s = first.other_s;
    c.per_node_s = c.fft_fill_s / std::max(1, p.nodes());
    return c;
  }
  const int nodes = p.nodes();
  c.history_s = history_cost(p, m);
  const double gathered = double(p.gathered_lines);
  if (p.separable) {  // seqsim/src/separable.hpp: no oversampled grid, no coil chunks
    const double bases = double(p.channels) * p.segments;
    c.raster_s = m.raster_s_per_voxel * p.fine_voxels();
    c.fft_fill_s =
        m.sep_weights_s_per_voxel * p.fine_voxels() * nodes +
        m.sep_y_s_per_point * p.fine_voxels() * bases * nodes +
        m.sep_slot_s_per_column * double(p.phase_slots) * p.grid.n[0] * p.grid.n[2] * bases;
    c.per_node_s = c.fft_fill_s / nodes;
    c.gather_s = m.sep_x_s_per_sample * gathered * p.samples * p.channels;
    c.other_s = m.recon_s_per_sample * double(p.lines) * p.samples * p.channels;
    return c;
  }
  const double slots =
      double(p.chunks.n_chunks()) * p.chunks.bases();  // idle slots of a last chunk still cost
  c.raster_s = m.raster_s_per_voxel * p.fine_voxels();
  const double slot_points = slots * p.oversampled_points();
  c.fft_fill_s = slot_points * (m.fft_fill_s_per_point * nodes + m.fft_rows_s_per_point);
  c.per_node_s = c.fft_fill_s / nodes;
  const double along_x = double(p.gathered_along_x);  // a subset of the gathered lines
  const int per_chunk = p.chunks.coils_per_chunk;
  const int groups = (p.channels + per_chunk - 1) / per_chunk;
  const double per_call = m.gather_s_per_call + m.gather_s_per_call_coil * per_chunk;
  c.gather_s =
      per_call * groups * p.samples * (gathered - along_x + m.gather_along_x_factor * along_x);
  const double grid_gib = p.grid_gib();
  c.other_s = m.first_touch_s_per_gib * grid_gib +
              m.recon_s_per_sample * double(p.lines) * p.samples * p.channels;
  return c;
}

std::string grid_text(const std::array<int, 3>& n) {
  return std::to_string(n[0]) + "x" + std::to_string(n[1]) + "x" + std::to_string(n[2]);
}

}  // namespace pmc::experiments
