#pragma once
// Time nodes: the scanner-frame effect weights (coils, B1, slab, shim, B0 orientation) depend on
// the pose (the slab also on G: NodeRule::slab_frame); they are evaluated at the poses of a few
// lines, the nodes (in time order), and a line between nodes i and i+1 takes (1−λ)·s_i + λ·s_{i+1},
// s_i its samples gathered from node i's weighted bases. The rigid motion itself is exact per line
// (k_O = Aᵀ k_S and the phase). Pose rule (default): λ is the line's pose projected onto the
// segment p_i → p_{i+1} (rotation vectors relative to R_i and translations, each divided by its
// tolerance); nodes are placed greedily so that each segment is at most the spacing long and every
// line between its ends lies within the tolerance of the interpolated pose. A move along one
// geodesic then needs nodes only by spacing, an oscillation about one axis only at its turning
// points. Time rule (the earlier one, kept for comparison): λ is the line's time fraction, and the
// tolerance bounds the miss of the pose interpolated linearly in time (nodes also at the start and
// end of every ramp).
#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

#include "pmc/phantoms/phantom.hpp"
#include "pmc/seqsim/engine.hpp"

namespace pmc::seqsim::detail {

struct NodeRule {
  double spacing_deg, spacing_mm;      // largest pose change between neighbouring nodes
  double tolerance_deg, tolerance_mm;  // largest miss of the interpolated pose between them
  NodeInterpolation interpolation = NodeInterpolation::pose;
  // The slab frame is part of the pose the rule interpolates (an effect that depends on G reaches
  // the object, engine.cpp): per line the slab normal in the object frame, n_O = AᵀG·ẑ, against
  // the angular spacing and tolerance, and its offset n_S·((I − A)c + d) against the mm ones.
  bool slab_frame = false;
  // Node reuse (EngineAccuracy::node_reuse; pose interpolation only): a segment may end at an
  // earlier node's pose (TimeNodes::pool).
  bool reuse = false;
};

struct TimeNodes {
  std::vector<int> lines;    // node line indices, increasing, first and last line included
  std::vector<double> next;  // per line between two nodes: its share λ of the later node (0 at
                             // nodes; snapped to 0 or 1 within 1e-7)
  // Per node, the line whose pose and G its weights are evaluated at: the node's own line, or for
  // a node the spin history added inside a stretch held at one node's pose, that node's line.
  std::vector<int> frame_line;
  // Per segment (node i → i+1): its lines share the nodes by their time fraction (both nodes at
  // one frame: a spin-history node pair), not by pose.
  std::vector<std::uint8_t> by_time;
  // Node reuse: per node, the weight set it takes (0, 1, … in order of first use); nodes of one
  // set share its frame line and its weights, which the engine computes once. Empty: one set per
  // node.
  std::vector<int> pool;
};

struct LineWeight {
  int line;
  double weight;  // node i's share of the line (1 at the node, 1−λ / λ towards its neighbours)
};

inline double angle_between(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  const Eigen::Quaterniond d = a.conjugate() * b;
  return 2 * std::atan2(d.vec().norm(), std::abs(d.w()));
}

NodeRule node_rule(const EngineOptions& o);
// Whether the slab profile can be below 1 anywhere on the object on some line of the plans: the
// object's extent along each line's slab normal (the exact support of its signal-carrying
// primitives at the line's pose) plus margin_mm against the flat top of the profile,
// slab/2 − edge/2. When it cannot, the slab weighs every voxel 1 whatever G is.
bool slab_reaches_object(const std::vector<const ScanPlan*>& plans,
                         const phantoms::Phantom& phantom, double margin_mm);
// One node without pose dependence or when every pose is within the tolerance of the first.
TimeNodes make_time_nodes(const ScanPlan& plan, const NodeRule& r, bool pose_dependent);
// The lines node i contributes to, in time order, with their weights (none of weight 0).
std::vector<LineWeight> node_lines(const TimeNodes& nodes, int n_lines, size_t i);
// The weight sets: one per node without reuse, else 1 + the largest pool index.
int weight_sets(const TimeNodes& nodes);
// The nodes of weight set q, in time order.
std::vector<size_t> nodes_of_set(const TimeNodes& nodes, int set);
// The lines weight set q contributes to (its nodes' node_lines, merged in line order; a line
// between two nodes of the set takes the sum of their shares).
std::vector<LineWeight> set_lines(const TimeNodes& nodes, int n_lines, int set);
// Per weight set q, the number of leading lines complete once sets 0..q are gathered.
std::vector<int> lines_done_after(const TimeNodes& nodes, int n_lines);
// The nodes line l is gathered from (Σ_i over node_lines(…, i)): 1 at a node, at a node's pose or
// with a single node (next = 0 or 1), 2 between two nodes.
inline int gathers_of(const TimeNodes& nodes, int l) {
  return (nodes.next[size_t(l)] > 0) + (nodes.next[size_t(l)] < 1);
}

}  // namespace pmc::seqsim::detail
