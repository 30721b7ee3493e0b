#include "time_nodes.hpp"

#include <algorithm>
#include <cmath>

namespace pmc::seqsim::detail {
namespace {

constexpr double kRad = M_PI / 180;

Eigen::Quaterniond q_of(const ScanPlan& plan, int l) {
  return plan.lines[size_t(l)].pose.q_scanner_from_object.normalized();
}
const Eigen::Vector3d& d_of(const ScanPlan& plan, int l) { return plan.lines[size_t(l)].pose.d_mm; }

using phantoms::from_rotation_vector;
using phantoms::rotation_vector;

bool within(const ScanPlan& plan, int l, const Eigen::Quaterniond& q, const Eigen::Vector3d& d,
            double tol_rad, double tol_mm) {
  return angle_between(q, q_of(plan, l)) <= tol_rad && (d - d_of(plan, l)).norm() <= tol_mm;
}

// The slab frame of line l (NodeRule::slab_frame): its normal in the object frame and its offset
// (the voxel's coordinate across the slab is n_O·x_O + offset; the FOV shift moves the slab).
struct SlabFrame {
  Eigen::Vector3d n;
  double offset;
};
SlabFrame slab_of(const ScanPlan& plan, int l) {
  const LinePlan& line = plan.lines[size_t(l)];
  const Eigen::Matrix3d A = q_of(plan, l).toRotationMatrix();
  const Eigen::Vector3d n_s = line.G.col(2);
  return {A.transpose() * n_s,
          n_s.dot(plan.centre_mm - A * plan.centre_mm + line.pose.d_mm - line.fov_shift_mm)};
}
double angle_of(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}
bool slab_within(const SlabFrame& a, const SlabFrame& b, double tol_rad, double tol_mm) {
  return angle_of(a.n, b.n) <= tol_rad && std::abs(a.offset - b.offset) <= tol_mm;
}

// The pose segment a → b, in units of the tolerance (rotation vector relative to R_a, translation).
struct Segment {
  Eigen::Quaterniond qa;
  Eigen::Vector3d da, r_rad, t_mm;
  double tol_rad, tol_mm;
  bool slab;
  SlabFrame sa{}, sb{};
  Segment(const ScanPlan& plan, int a, int b, const NodeRule& rule)
      : qa(q_of(plan, a)),
        da(d_of(plan, a)),
        tol_rad(rule.tolerance_deg * kRad),
        tol_mm(rule.tolerance_mm),
        slab(rule.slab_frame) {
    r_rad = rotation_vector(qa.conjugate() * q_of(plan, b));
    t_mm = d_of(plan, b) - da;
    if (slab) sa = slab_of(plan, a), sb = slab_of(plan, b);
  }
  // The line's pose projected onto the segment, clamped to [0, 1] (0 when the segment is a point).
  double lambda(const ScanPlan& plan, int l) const {
    const Eigen::Vector3d r = rotation_vector(qa.conjugate() * q_of(plan, l)),
                          t = d_of(plan, l) - da;
    double along = r.dot(r_rad) / (tol_rad * tol_rad) + t.dot(t_mm) / (tol_mm * tol_mm),
           length2 =
               r_rad.squaredNorm() / (tol_rad * tol_rad) + t_mm.squaredNorm() / (tol_mm * tol_mm);
    if (slab) {  // the normal's change (small angles: the chord) and the offset's, likewise
      const SlabFrame sl = slab_of(plan, l);
      const Eigen::Vector3d dn = sb.n - sa.n;
      const double doff = sb.offset - sa.offset;
      along += (sl.n - sa.n).dot(dn) / (tol_rad * tol_rad) +
               (sl.offset - sa.offset) * doff / (tol_mm * tol_mm);
      length2 += dn.squaredNorm() / (tol_rad * tol_rad) + doff * doff / (tol_mm * tol_mm);
    }
    return length2 > 0 ? std::clamp(along / length2, 0.0, 1.0) : 0.0;
  }
  bool holds(const ScanPlan& plan, int l, double lam) const {
    if (slab) {
      const SlabFrame at{((1 - lam) * sa.n + lam * sb.n).normalized(),
                         (1 - lam) * sa.offset + lam * sb.offset};
      if (!slab_within(at, slab_of(plan, l), tol_rad, tol_mm)) return false;
    }
    return within(plan, l, qa * from_rotation_vector(lam * r_rad), da + lam * t_mm, tol_rad,
                  tol_mm);
  }
};

double time_lambda(const ScanPlan& plan, int a, int b, int l) {
  const double span = plan.lines[size_t(b)].t_echo_s - plan.lines[size_t(a)].t_echo_s;
  return span > 0 ? (plan.lines[size_t(l)].t_echo_s - plan.lines[size_t(a)].t_echo_s) / span : 0.0;
}

// Every line strictly between lo and b is within the tolerance of its pose interpolated on the
// segment a → b (a = lo: the segment starts at the first line; node reuse: at the pose of the node
// line lo takes).
bool interpolates(const ScanPlan& plan, int a, int lo, int b, const NodeRule& r) {
  const Segment seg(plan, a, b, r);
  const Eigen::Quaterniond qb = q_of(plan, b);
  for (int l = lo + 1; l < b; ++l) {
    if (r.interpolation == NodeInterpolation::pose) {
      if (!seg.holds(plan, l, seg.lambda(plan, l))) return false;
    } else {
      const double lam = time_lambda(plan, lo, b, l);
      if (!within(plan, l, seg.qa.slerp(lam, qb), (1 - lam) * seg.da + lam * d_of(plan, b),
                  seg.tol_rad, seg.tol_mm))
        return false;
      if (r.slab_frame && !slab_within({((1 - lam) * seg.sa.n + lam * seg.sb.n).normalized(),
                                        (1 - lam) * seg.sa.offset + lam * seg.sb.offset},
                                       slab_of(plan, l), seg.tol_rad, seg.tol_mm))
        return false;
    }
  }
  return true;
}

bool within_spacing(const ScanPlan& plan, int a, int b, const NodeRule& r) {
  return angle_between(q_of(plan, a), q_of(plan, b)) <= r.spacing_deg * kRad &&
         (d_of(plan, b) - d_of(plan, a)).norm() <= r.spacing_mm &&
         (!r.slab_frame ||
          slab_within(slab_of(plan, a), slab_of(plan, b), r.spacing_deg * kRad, r.spacing_mm));
}

// Time rule: the last line within the spacing of node i, moved earlier (bisection) until the
// linear-in-time interpolation holds.
int next_node_time(const ScanPlan& plan, int i, const NodeRule& r) {
  const int n = int(plan.lines.size());
  int far = i + 1;
  while (far + 1 < n && within_spacing(plan, i, far + 1, r)) ++far;
  int lo = i + 1, hi = far;
  if (interpolates(plan, i, i, hi, r)) return hi;
  while (hi - lo > 1) {
    const int mid = lo + (hi - lo) / 2;
    (interpolates(plan, i, i, mid, r) ? lo : hi) = mid;
  }
  return lo;
}

// The line in (i, j] farthest from line from's pose (rotation and translation in units of their
// tolerances), the later one on ties.
int farthest_line(const ScanPlan& plan, int from, int i, int j, const NodeRule& r) {
  const Eigen::Quaterniond qi = q_of(plan, from);
  const double tol_rad = r.tolerance_deg * kRad;
  int best = j;
  double best_d2 = -1;
  for (int l = j; l > i; --l) {
    const double a = angle_between(qi, q_of(plan, l)) / tol_rad,
                 t = (d_of(plan, l) - d_of(plan, from)).norm() / r.tolerance_mm, d2 = a * a + t * t;
    if (d2 > best_d2) {
      best_d2 = d2;
      best = l;
    }
  }
  return best;
}

// Pose rule: galloping then bisection for the farthest end whose segment is within the spacing
// and interpolates (each accepted end is checked, so the result always holds; the next line is
// always accepted). O(lines · log lines) per node. The segment starts at line a's pose (the pose
// of the node line i takes; a = i without reuse).
int next_node_pose(const ScanPlan& plan, int a, int i, const NodeRule& r) {
  const int n = int(plan.lines.size());
  auto ok = [&](int j) { return within_spacing(plan, a, j, r) && interpolates(plan, a, i, j, r); };
  int good = i + 1, bad = -1;
  for (int off = 2;; off *= 2) {
    const int j = std::min(i + off, n - 1);
    if (j <= good) return good;
    if (!ok(j)) {
      bad = j;
      break;
    }
    good = j;
  }
  while (bad - good > 1) {
    const int mid = good + (bad - good) / 2;
    (ok(mid) ? good : bad) = mid;
  }
  // The farthest end found may lie past a turning point (the way back is within the tolerance of
  // the segment); the line farthest from node i is then the better node: its segment misses
  // nothing.
  const int turn = farthest_line(plan, a, i, good, r);
  return turn < good && ok(turn) ? turn : good;
}

// A line at (or within rounding of) a node's pose takes that node alone: its other share would be
// below float precision of the samples anyway (λ·|s_{i+1} − s_i| ≤ 1e-7·|s|), and a zero share is
// not gathered (node_lines), which halves the gather of a scan's still stretches.
double snap(double lam) {
  constexpr double kSnap = 1e-7;
  return lam < kSnap ? 0.0 : lam > 1 - kSnap ? 1.0 : lam;
}

// Node reuse (NodeRule::reuse): the farthest line j in (i, limit] within the tolerance of an
// existing node's pose such that the segment from line a's pose (the node line i takes) to that
// node's holds every line in (i, j); line −1 when there is none.
struct ReuseEnd {
  int line = -1, node = -1;
};
ReuseEnd reuse_end(const ScanPlan& plan, int a, int i, int limit, const std::vector<int>& frames,
                   const NodeRule& r) {
  const double tol = r.tolerance_deg * kRad;
  ReuseEnd best;
  for (int p = 0; p < int(frames.size()); ++p) {
    const int b = frames[size_t(p)];
    if (!within_spacing(plan, a, b, r)) continue;
    const Segment seg(plan, a, b, r);
    const Eigen::Quaterniond qb = q_of(plan, b);
    const SlabFrame sb = r.slab_frame ? slab_of(plan, b) : SlabFrame{};
    for (int l = i + 1; l <= limit; ++l) {
      const bool at_node =
          within(plan, l, qb, d_of(plan, b), tol, r.tolerance_mm) &&
          (!r.slab_frame || slab_within(sb, slab_of(plan, l), tol, r.tolerance_mm));
      if (at_node && l > best.line) best = {l, p};
      if (!seg.holds(plan, l, seg.lambda(plan, l))) break;
    }
  }
  return best;
}

}  // namespace

bool slab_reaches_object(const std::vector<const ScanPlan*>& plans,
                         const phantoms::Phantom& phantom, double margin_mm) {
  std::vector<const phantoms::Primitive*> prims;
  for (const auto& prim : phantom.primitives) {
    const auto t = size_t(prim.tissue);
    if (t < phantom.tissues.size() && phantom.tissues[t].pd == 0) continue;  // no signal
    prims.push_back(&prim);
  }
  // A bound first: the box around those primitives (object frame) along each line's slab normal.
  // Where the box stays within the flat top so does every primitive in it; only the lines where it
  // does not are checked primitive by primitive (the same answer, at a fraction of the cost).
  Eigen::AlignedBox3d box;
  for (const phantoms::Primitive* prim : prims) box.extend(prim->bounds_mm());
  if (box.isEmpty()) return false;
  const Eigen::Vector3d box_centre = box.center(), box_half = 0.5 * box.sizes();
  for (const ScanPlan* plan : plans) {
    const double flat = 0.5 * (plan->protocol.slab_mm - plan->protocol.slab_edge_mm) - margin_mm;
    if (flat <= 0) return true;
    const LinePlan* last = nullptr;
    for (const LinePlan& l : plan->lines) {
      if (last && l.G == last->G &&
          l.pose.q_scanner_from_object.coeffs() == last->pose.q_scanner_from_object.coeffs() &&
          l.pose.d_mm == last->pose.d_mm && l.fov_shift_mm == last->fov_shift_mm)
        continue;
      last = &l;
      const Eigen::Matrix3d A = l.pose.q_scanner_from_object.normalized().toRotationMatrix();
      const Eigen::Vector3d n = l.G.col(2),
                            shift = plan->centre_mm - A * plan->centre_mm + l.pose.d_mm -
                                    l.fov_shift_mm;  // the slab's centre moves with the shift
      const Eigen::Vector3d u_box = A.transpose() * n;
      if (std::abs(n.dot(A * box_centre + shift)) + box_half.cwiseProduct(u_box).cwiseAbs().sum() <=
          flat)
        continue;
      for (const phantoms::Primitive* prim : prims) {
        // The support of the posed primitive along n: n·centre ± the local shape's support.
        const Eigen::Vector3d u = (A * prim->R_object_from_local).transpose() * n;
        const Eigen::Vector3d& a = prim->semi_axes_mm;
        double reach = 0;
        switch (prim->kind) {
          case phantoms::ShapeKind::kEllipsoid:
            reach = a.cwiseProduct(u).norm();
            break;
          case phantoms::ShapeKind::kBox:
            reach = a.cwiseProduct(u).cwiseAbs().sum();
            break;
          case phantoms::ShapeKind::kCylinder:
            reach = std::hypot(a.x() * u.x(), a.y() * u.y()) + a.z() * std::abs(u.z());
            break;
        }
        const double centre = n.dot(A * prim->centre_mm + shift);
        if (std::abs(centre) + reach > flat) return true;
      }
    }
  }
  return false;
}

NodeRule node_rule(const EngineOptions& o) {
  NodeRule r{o.accuracy.node_rotation_deg, o.accuracy.node_translation_mm,
             o.accuracy.node_tolerance_deg, o.accuracy.node_tolerance_mm,
             o.accuracy.node_interpolation};
  r.reuse = o.accuracy.node_reuse;
  return r;
}

TimeNodes make_time_nodes(const ScanPlan& plan, const NodeRule& r, bool pose_dependent) {
  const int n = int(plan.lines.size());
  TimeNodes out;
  out.lines = {0};
  out.next.assign(size_t(n), 0.0);
  out.frame_line = {0};
  if (!pose_dependent || n <= 1) return out;
  bool still = true;
  for (int l = 1; l < n && still; ++l)
    still = within(plan, l, q_of(plan, 0), d_of(plan, 0), r.tolerance_deg * kRad, r.tolerance_mm) &&
            (!r.slab_frame || slab_within(slab_of(plan, 0), slab_of(plan, l),
                                          r.tolerance_deg * kRad, r.tolerance_mm));
  if (still) return out;                                                     // one set of weights
  const bool reuse = r.reuse && r.interpolation == NodeInterpolation::pose;  // pose rule only
  std::vector<int> frames{0};  // reuse: each weight set's frame line
  if (reuse) out.pool = {0};
  for (int i = 0; i < n - 1;) {
    const int a = out.frame_line.back();  // the pose of the weights line i takes
    int j = r.interpolation == NodeInterpolation::pose ? next_node_pose(plan, a, i, r)
                                                       : next_node_time(plan, i, r);
    int frame = j, set = int(frames.size());
    if (reuse) {
      // An earlier node's weights when a segment to its pose holds the lines up to one near it:
      // preferred to a new node however far the new one would reach (a node costs a fill and FFT
      // of every basis, a segment end nothing).
      const ReuseEnd e = reuse_end(plan, a, i, std::min(n - 1, j + (j - i)), frames, r);
      if (e.line > i) j = e.line, frame = frames[size_t(e.node)], set = e.node;
    }
    const Segment seg(plan, a, frame, r);
    for (int l = i + 1; l < j; ++l)
      out.next[size_t(l)] =
          snap(r.interpolation == NodeInterpolation::pose ? seg.lambda(plan, l)
                                                          : time_lambda(plan, i, j, l));
    out.lines.push_back(j);
    out.frame_line.push_back(frame);
    out.by_time.push_back(0);
    if (reuse) {
      if (set == int(frames.size())) frames.push_back(j);
      out.pool.push_back(set);
    }
    i = j;
  }
  return out;
}

int weight_sets(const TimeNodes& nodes) {
  if (nodes.pool.empty()) return int(nodes.lines.size());
  return 1 + *std::max_element(nodes.pool.begin(), nodes.pool.end());
}

std::vector<size_t> nodes_of_set(const TimeNodes& nodes, int set) {
  if (nodes.pool.empty()) return {size_t(set)};
  std::vector<size_t> out;
  for (size_t i = 0; i < nodes.pool.size(); ++i)
    if (nodes.pool[i] == set) out.push_back(i);
  return out;
}

std::vector<LineWeight> set_lines(const TimeNodes& nodes, int n_lines, int set) {
  const std::vector<size_t> of = nodes_of_set(nodes, set);
  if (of.size() == 1) return node_lines(nodes, n_lines, of.front());
  std::vector<LineWeight> all;
  for (size_t i : of) {
    const std::vector<LineWeight> l = node_lines(nodes, n_lines, i);
    all.insert(all.end(), l.begin(), l.end());
  }
  std::sort(all.begin(), all.end(),
            [](const LineWeight& x, const LineWeight& y) { return x.line < y.line; });
  std::vector<LineWeight> out;  // a line between two nodes of one set takes both shares
  for (const LineWeight& w : all) {
    if (!out.empty() && out.back().line == w.line)
      out.back().weight += w.weight;
    else
      out.push_back(w);
  }
  return out;
}

std::vector<int> lines_done_after(const TimeNodes& nodes, int n_lines) {
  const int sets = weight_sets(nodes);
  // Per line the last set (in set order) it is gathered from; a prefix of lines is done once
  // every line in it has its last set done.
  std::vector<int> last(size_t(n_lines), 0);
  for (int q = 0; q < sets; ++q)
    for (const LineWeight& w : set_lines(nodes, n_lines, q)) last[size_t(w.line)] = q;
  std::vector<int> done(size_t(sets), 0);
  int need = 0, l = 0;
  for (int q = 0; q < sets; ++q) {
    while (l < n_lines && std::max(need, last[size_t(l)]) <= q)
      need = std::max(need, last[size_t(l++)]);
    done[size_t(q)] = l;
  }
  return done;
}

std::vector<LineWeight> node_lines(const TimeNodes& nodes, int n_lines, size_t i) {
  std::vector<LineWeight> out;
  if (nodes.lines.size() == 1) {
    for (int l = 0; l < n_lines; ++l) out.push_back({l, 1.0});
    return out;
  }
  const int at = nodes.lines[i];
  if (i > 0)
    for (int l = nodes.lines[i - 1] + 1; l < at; ++l)
      if (nodes.next[size_t(l)] > 0) out.push_back({l, nodes.next[size_t(l)]});
  out.push_back({at, 1.0});
  if (i + 1 < nodes.lines.size())
    for (int l = at + 1; l < nodes.lines[i + 1]; ++l)
      if (nodes.next[size_t(l)] < 1) out.push_back({l, 1 - nodes.next[size_t(l)]});
  return out;
}

}  // namespace pmc::seqsim::detail
