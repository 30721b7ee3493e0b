#include "spin_history.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "parallel.hpp"
#include "pmc/core/error.hpp"

namespace pmc::seqsim::detail {

SpinHistory::SpinHistory(const VoxelPhysics& physics, const phantoms::Phantom& phantom,
                         const Protocol& p, int threads, int stride)
    : physics_(physics), threads_(threads), flip_rad_(p.flip_deg * M_PI / 180) {
  const FineObject& obj = physics.object();
  if (obj.history_tissues.size() != obj.active.size() ||
      obj.history_share.size() != obj.active.size())
    throw internal_error("spin history: the fine object was built without tissue shares");
  for (const auto& t : phantom.tissues) {
    const double e1 = t.t1_ms > 0 ? std::exp(-p.tr_ms / t.t1_ms) : 0.0;
    e1_.push_back(e1);
    log_e1_.push_back(e1 > 0 ? std::log(e1) : -std::numeric_limits<double>::infinity());
    ernst_nominal_.push_back(std::sin(flip_rad_) * (1 - e1) / (1 - std::cos(flip_rad_) * e1));
  }
  for (size_t a = 0; a < obj.active.size(); a += size_t(std::max(1, stride))) {
    voxel_.push_back(obj.active[a]);
    tissue_.push_back(obj.history_tissues[a]);
    share_.push_back(obj.history_share[a]);
  }
  mz_[0].assign(share_.size(), 1.0);
  mz_[1].assign(share_.size(), 1.0);
}

void SpinHistory::flips(const PoseFrame& f, Flips& out) const {
  const size_t n = voxel_.size();
  out.c.resize(n);
  out.s.resize(n);
  out.log_c.resize(n);
  parallel_ranges(int(n), threads_, [&](int b, int e) {
    for (int a = b; a < e; ++a) {
      const double alpha = flip_rad_ * physics_.flip_scale(voxel_[size_t(a)], f);
      const double c = std::cos(alpha);
      out.c[size_t(a)] = c;
      out.s[size_t(a)] = std::sin(alpha);
      out.log_c[size_t(a)] = c > 0 ? std::log(c) : std::numeric_limits<double>::quiet_NaN();
    }
  });
}

namespace {
double steady(double e1, double c) { return (1 - e1) / (1 - e1 * c); }
}  // namespace

void SpinHistory::start(const Flips& f, SpinStart start, int dummy) {
  const size_t n = share_.size();
  parallel_ranges(int(n), threads_, [&](int b, int e) {
    for (int a = b; a < e; ++a)
      for (int k = 0; k < 2; ++k) {
        const double e1 = e1_[tissue_[size_t(a)][size_t(k)]], c = f.c[size_t(a)];
        mz_[size_t(k)][size_t(a)] =
            start == SpinStart::steady
                ? steady(e1, c)
                : steady(e1, c) + (1 - steady(e1, c)) * std::pow(e1 * c, double(dummy));
      }
  });
}

void SpinHistory::hold(const Flips& f, long n) {
  if (n <= 0) return;
  const size_t count = share_.size();
  const double dn = double(n);
  if (f.log_c.size() != f.c.size() || f.c.size() != count)
    throw internal_error("spin history: flips of " + std::to_string(f.c.size()) +
                         " voxels for a history of " + std::to_string(count));
  parallel_ranges(int(count), threads_, [&](int b, int e) {
    for (int a = b; a < e; ++a)
      for (int k = 0; k < 2; ++k) {
        if (k == 1 && share_[size_t(a)] == 1.0f) continue;
        const int t = tissue_[size_t(a)][size_t(k)];
        const double e1 = e1_[size_t(t)], c = f.c[size_t(a)];
        const double mss = steady(e1, c);
        double& mz = mz_[size_t(k)][size_t(a)];
        const double dev = mz - mss;
        if (dev == 0) {
          mz = mss;
          continue;
        }
        // (E1·cos α)^n: from the logarithms (one exp instead of a pow) where cos α > 0.
        const double lc = f.log_c[size_t(a)];
        const double rn =
            std::isnan(lc) ? std::pow(e1 * c, dn) : std::exp(dn * (log_e1_[size_t(t)] + lc));
        mz = mss + dev * rn;
      }
  });
}

void SpinHistory::step(const Flips& fa, const Flips& fb, double lambda) {
  const size_t count = share_.size();
  parallel_ranges(int(count), threads_, [&](int b, int e) {
    for (int a = b; a < e; ++a) {
      const double c = lambda == 0   ? fa.c[size_t(a)]
                       : lambda == 1 ? fb.c[size_t(a)]
                                     : (1 - lambda) * fa.c[size_t(a)] + lambda * fb.c[size_t(a)];
      for (int k = 0; k < 2; ++k) {
        if (k == 1 && share_[size_t(a)] == 1.0f) continue;
        const double e1 = e1_[tissue_[size_t(a)][size_t(k)]];
        double& mz = mz_[size_t(k)][size_t(a)];
        mz = 1 + (mz * c - 1) * e1;
      }
    }
  });
}

void SpinHistory::steps(const Flips& fa, const Flips& fb, const std::vector<double>& lambdas) {
  if (lambdas.empty()) return;
  const size_t count = share_.size();
  parallel_ranges(int(count), threads_, [&](int b, int e) {
    constexpr int kBlock = 256;
    double ca[kBlock], dc[kBlock], e1[2][kBlock], mz[2][kBlock];
    for (int v0 = b; v0 < e; v0 += kBlock) {
      const int nb = std::min(kBlock, e - v0);
      for (int i = 0; i < nb; ++i) {
        const size_t a = size_t(v0 + i);
        ca[i] = fa.c[a];
        dc[i] = fb.c[a] - fa.c[a];
        for (int k = 0; k < 2; ++k) {
          e1[k][i] = e1_[tissue_[a][size_t(k)]];
          mz[k][i] = mz_[size_t(k)][a];
        }
      }
      for (double lam : lambdas)
        for (int k = 0; k < 2; ++k)
          for (int i = 0; i < nb; ++i) {
            const double c = ca[i] + lam * dc[i];
            mz[k][i] = 1 + (mz[k][i] * c - 1) * e1[k][i];
          }
      for (int i = 0; i < nb; ++i)
        for (int k = 0; k < 2; ++k) mz_[size_t(k)][size_t(v0 + i)] = mz[k][i];
    }
  });
}

double SpinHistory::share_weighted(size_t a, double m0, double m1) const {
  const auto& t = tissue_[a];
  const double w = share_[a];
  double h = w * m0 / ernst_nominal_[t[0]];
  if (w < 1) h += (1 - w) * m1 / ernst_nominal_[t[1]];
  return h;
}

void SpinHistory::factors(const Flips& f, std::vector<float>& out) const {
  const size_t count = share_.size();
  out.resize(count);
  parallel_ranges(int(count), threads_, [&](int b, int e) {
    for (size_t a = size_t(b); a < size_t(e); ++a)
      out[a] = float(share_weighted(a, mz_[0][a], mz_[1][a]) * f.s[a]);
  });
}

void SpinHistory::steady_factors(const Flips& f, std::vector<float>& out) const {
  const size_t count = share_.size();
  out.resize(count);
  parallel_ranges(int(count), threads_, [&](int b, int e) {
    for (size_t a = size_t(b); a < size_t(e); ++a) {
      const auto& t = tissue_[a];
      out[a] =
          float(share_weighted(a, steady(e1_[t[0]], f.c[a]), steady(e1_[t[1]], f.c[a])) * f.s[a]);
    }
  });
}

void SpinHistory::deviation_at(const Flips& fa, const Flips& fb, double lambda, float* out) const {
  const size_t count = share_.size();
  parallel_ranges(int(count), threads_, [&](int b, int e) {
    for (int a = b; a < e; ++a) {
      double c, s;
      if (lambda == 0) {
        c = fa.c[size_t(a)], s = fa.s[size_t(a)];
      } else {
        c = (1 - lambda) * fa.c[size_t(a)] + lambda * fb.c[size_t(a)];
        s = std::sqrt(std::max(0.0, 1 - c * c));
      }
      const auto& t = tissue_[size_t(a)];
      out[size_t(a)] = float(share_weighted(size_t(a), mz_[0][size_t(a)] - steady(e1_[t[0]], c),
                                            mz_[1][size_t(a)] - steady(e1_[t[1]], c)) *
                             s);
    }
  });
}

SpinHistory::Deviation SpinHistory::deviation(const Flips& f, double floor) const {
  const int slices = std::max(1, threads_);
  std::vector<Deviation> part(static_cast<size_t>(slices));
  parallel_slices(int(share_.size()), slices, [&](int th, int b, int e) {
    Deviation& d = part[size_t(th)];
    for (int ai = b; ai < e; ++ai) {
      const size_t a = size_t(ai);
      const auto& t = tissue_[a];
      const double w = share_[a], c = f.c[a], s = f.s[a];
      for (int k = 0; k < (w < 1 ? 2 : 1); ++k) {
        const double e1 = e1_[t[size_t(k)]];
        const double dev = std::abs((k == 0 ? w : 1 - w) * (mz_[size_t(k)][a] - steady(e1, c)) * s /
                                    ernst_nominal_[t[size_t(k)]]);
        if (!(dev > floor)) continue;
        d.max = std::max(d.max, dev);
        d.r_slow = std::max(d.r_slow, e1 * c);
        d.r_fast = std::min(d.r_fast, e1 * c);
      }
    }
  });
  Deviation d;
  for (const Deviation& p : part) {
    d.max = std::max(d.max, p.max);
    d.r_slow = std::max(d.r_slow, p.r_slow);
    d.r_fast = std::min(d.r_fast, p.r_fast);
  }
  return d;
}

}  // namespace pmc::seqsim::detail

namespace pmc::seqsim::detail {

double chord_miss(double r, long delta) {
  if (delta <= 1 || !(r > 0) || r >= 1) return 0;
  // e(m) = (1 − m/Δ) + (m/Δ)·r^Δ − r^m ≥ 0 (r^m is convex); its maximum where r^m·ln r =
  // (r^Δ − 1)/Δ, checked at the integers around it.
  const double d = double(delta), lr = std::log(r), rd = std::pow(r, d);
  const double m_star = std::log((rd - 1) / (d * lr)) / lr;
  double worst = 0;
  for (double m : {std::floor(m_star), std::ceil(m_star)}) {
    m = std::clamp(m, 0.0, d);
    worst = std::max(worst, (1 - m / d) + (m / d) * rd - std::pow(r, m));
  }
  return worst;
}

void map_history(const FineObject& truth, const std::vector<std::int32_t>& dense_truth,
                 const FineObject& apparent, const std::vector<float>& factors,
                 std::vector<float>& out) {
  const phantoms::Grid3& g = apparent.grid;
  out.assign(apparent.active.size(), 1.0f);
  for (size_t a = 0; a < apparent.active.size(); ++a) {
    const std::uint32_t v = apparent.active[a];
    const int i = int(v % std::uint32_t(g.n[0])),
              j = int((v / std::uint32_t(g.n[0])) % std::uint32_t(g.n[1])),
              k = int(v / (std::uint32_t(g.n[0]) * std::uint32_t(g.n[1])));
    Eigen::Vector3d x = g.position_mm(i, j, k);
    if (!apparent.origin_offset_mm.empty()) x += apparent.origin_offset_mm[v].cast<double>();
    const Eigen::Vector3d u = (truth.grid.direction.transpose() * (x - truth.grid.origin_mm))
                                  .cwiseQuotient(truth.grid.spacing_mm);
    const int ti = int(std::lround(u.x())), tj = int(std::lround(u.y())),
              tk = int(std::lround(u.z()));
    if (ti < 0 || tj < 0 || tk < 0 || ti >= truth.grid.n[0] || tj >= truth.grid.n[1] ||
        tk >= truth.grid.n[2])
      continue;
    const std::int32_t t = dense_truth[truth.grid.index(ti, tj, tk)];
    if (t >= 0) out[a] = factors[size_t(t)];
  }
}

PoseFrame node_frame(const ScanPlan& plan, const TimeNodes& nodes, size_t i,
                     const VoxelPhysics& physics) {
  const int fl = nodes.frame_line.empty() ? nodes.lines[i] : nodes.frame_line[i];
  const LinePlan& l = plan.lines[size_t(fl)];
  return physics.line_frame(l);
}

namespace {

// The share of node i+1 of line l (node i's line: 0).
double share_of(const TimeNodes& nodes, size_t i, int l) {
  return l == nodes.lines[i] ? 0.0 : nodes.next[size_t(l)];
}

// Excitations of lines [from, to) of segment i at their shares, runs of share 0 or 1 in closed
// form.
void excite(const TimeNodes& nodes, size_t i, int from, int to, const Flips& fa, const Flips& fb,
            SpinHistory& h) {
  std::vector<double> lambdas;
  for (int l = from; l < to;) {
    const double lam = share_of(nodes, i, l);
    int e = l + 1;
    if (lam == 0 || lam == 1) {
      while (e < to && share_of(nodes, i, e) == lam) ++e;
      h.hold(lam == 0 ? fa : fb, e - l);
    } else {
      lambdas.clear();
      lambdas.push_back(lam);
      for (; e < to; ++e) {
        const double next = share_of(nodes, i, e);
        if (next == 0 || next == 1) break;
        lambdas.push_back(next);
      }
      h.steps(fa, fb, lambdas);
    }
    l = e;
  }
}

// History nodes in a run of lines [k, end) held at flips f, starting with the state at line k:
// greedy, each as far as the chord's miss allows; returns the node lines (after k; `end` itself
// only when end_is_node is false it is never returned). The state ends at line `end`.
std::vector<int> place_in_run(SpinHistory& h, const Flips& f, int k, int end, double tol,
                              bool end_is_node, bool node_at_start) {
  std::vector<int> out;
  bool first = true;
  while (k < end) {
    const SpinHistory::Deviation d = h.deviation(f, tol * 1e-3);
    if (d.max <= tol) break;
    if (first && node_at_start) out.push_back(k);
    first = false;
    // The deviation at most d.max·r_slow^m at m TRs on; the chord's miss at most the fastest
    // decay's.
    auto miss = [&](long delta) {
      return d.max * std::max(chord_miss(d.r_fast, delta), chord_miss(d.r_slow, delta));
    };
    long delta = 1;
    const long room = end - k;
    while (delta * 2 <= room && miss(delta * 2) <= tol) delta *= 2;
    long lo = delta, hi = std::min(room, delta * 2);
    while (hi - lo > 1) {
      const long mid = (lo + hi) / 2;
      (miss(mid) <= tol ? lo : hi) = mid;
    }
    if (hi == room && miss(room) <= tol) lo = room;
    h.hold(f, lo);
    k += int(lo);
    if (k < end || !end_is_node) out.push_back(k);
  }
  if (k < end) h.hold(f, end - k);
  // A node at `end` (the run's last line) of a run that is not closed by a node is kept only
  // inside the scan's lines.
  return out;
}

}  // namespace

const Flips& FlipCache::at(size_t i, const Flips* keep) {
  const int fl = pose_.frame_line.empty() ? pose_.lines[i] : pose_.frame_line[i];
  for (size_t k = 0; k < 2; ++k)
    if (line_[k] == fl) return f_[k];
  // The slot that is not `keep`'s (the second while the first is empty or kept).
  size_t k = line_[0] < 0 ? 0 : 1;
  if (keep == f_.data()) k = 1;
  if (keep == f_.data() + 1) k = 0;
  h_.flips(node_frame(plan_, pose_, i, physics_), f_[k]);
  line_[k] = fl;
  return f_[k];
}

void excite_lines(const TimeNodes& pose, int from, int to, FlipCache& flips, SpinHistory& h) {
  if (from >= to) return;
  if (pose.lines.size() == 1) {  // one frame for the whole scan
    h.hold(flips.at(0), to - from);
    return;
  }
  size_t i =
      size_t(std::upper_bound(pose.lines.begin(), pose.lines.end(), from) - pose.lines.begin()) - 1;
  for (; i + 1 < pose.lines.size() && pose.lines[i] < to; ++i) {
    const int a = std::max(from, pose.lines[i]), b = std::min(to, pose.lines[i + 1]);
    if (a >= b) continue;
    const Flips& fa = flips.at(i);
    const Flips& fb = flips.at(i + 1, &fa);
    excite(pose, i, a, b, fa, fb, h);
  }
}

void line_deviation(const TimeNodes& pose, int l, FlipCache& flips, const SpinHistory& h,
                    std::vector<float>& out) {
  out.resize(h.voxels());
  if (pose.lines.size() == 1) {
    h.deviation_at(flips.at(0), flips.at(0), 0.0, out.data());
    return;
  }
  size_t i =
      size_t(std::upper_bound(pose.lines.begin(), pose.lines.end(), l) - pose.lines.begin()) - 1;
  if (i + 1 == pose.lines.size()) {  // the last node's line
    h.deviation_at(flips.at(i), flips.at(i), 0.0, out.data());
    return;
  }
  const Flips& fa = flips.at(i);
  const Flips& fb = flips.at(i + 1, &fa);
  h.deviation_at(fa, fb, share_of(pose, i, l), out.data());
}

TimeNodes deviation_nodes(const ScanPlan& plan, const TimeNodes& pose, SpinHistory& h,
                          const VoxelPhysics& physics, double tol, double* max_deviation) {
  const int n = int(plan.lines.size());
  const size_t nv = h.voxels();
  // Every line's deviation on the tracked voxels, line by line along the pose nodes.
  std::vector<float> dev(size_t(n) * nv);
  FlipCache cache(plan, pose, physics, h);
  h.start(cache.at(0), plan.protocol.start, plan.protocol.dummy_trs);
  if (pose.lines.size() == 1) {
    for (int l = 0; l < n; ++l) {
      h.deviation_at(cache.at(0), cache.at(0), 0.0, dev.data() + size_t(l) * nv);
      h.hold(cache.at(0), 1);
    }
  } else {
    for (size_t i = 0; i + 1 < pose.lines.size(); ++i) {
      const int a = pose.lines[i], b = pose.lines[i + 1];
      const Flips& fa = cache.at(i);
      const Flips& fb = cache.at(i + 1, &fa);
      for (int l = a; l < b; ++l) {
        const double lam = share_of(pose, i, l);
        h.deviation_at(fa, fb, lam, dev.data() + size_t(l) * nv);
        if (lam == 0 || lam == 1)
          h.hold(lam == 0 ? fa : fb, 1);
        else
          h.step(fa, fb, lam);
      }
    }
    const Flips& last = cache.at(pose.lines.size() - 1);
    h.deviation_at(last, last, 0.0, dev.data() + size_t(n - 1) * nv);
  }
  double worst = 0;
  for (float v : dev) worst = std::max(worst, double(std::abs(v)));
  if (max_deviation) *max_deviation = worst;
  TimeNodes out;
  out.next.assign(size_t(n), 0.0);
  if (worst <= tol) return out;  // no nodes: the deviation is within the tolerance everywhere
  // Segment [a, b] holds when every line between misses the chord by at most tol on every voxel.
  auto holds = [&](int a, int b) {
    const float* da = dev.data() + size_t(a) * nv;
    const float* db = dev.data() + size_t(b) * nv;
    for (int m = a + 1; m < b; ++m) {
      const double mu = double(m - a) / double(b - a);
      const float* dm = dev.data() + size_t(m) * nv;
      for (size_t v = 0; v < nv; ++v)
        if (std::abs(double(dm[v]) - ((1 - mu) * double(da[v]) + mu * double(db[v]))) > tol)
          return false;
    }
    return true;
  };
  out.lines = {0};
  for (int a = 0; a < n - 1;) {
    const int room = n - 1 - a;
    int d = 1;
    while (d * 2 <= room && holds(a, a + d * 2)) d *= 2;
    int lo = d, hi = std::min(room, d * 2);
    while (hi - lo > 1) {
      const int mid = (lo + hi) / 2;
      (holds(a, a + mid) ? lo : hi) = mid;
    }
    if (hi == room && holds(a, n - 1)) lo = room;
    a += lo;
    out.lines.push_back(a);
  }
  out.frame_line = out.lines;
  out.by_time.assign(out.lines.size() - 1, 1);
  for (size_t k = 0; k + 1 < out.lines.size(); ++k)
    for (int l = out.lines[k] + 1; l < out.lines[k + 1]; ++l)
      out.next[size_t(l)] = double(l - out.lines[k]) / double(out.lines[k + 1] - out.lines[k]);
  return out;
}

void advance_history(const ScanPlan& plan, const TimeNodes& nodes, size_t i, const Flips& fa,
                     const Flips& fb, SpinHistory& h) {
  (void)plan;
  const int a = nodes.lines[i], b = nodes.lines[i + 1];
  if (!nodes.by_time.empty() && nodes.by_time[i]) {
    h.hold(fa, b - a);  // both nodes at one frame: fa = fb
    return;
  }
  excite(nodes, i, a, b, fa, fb, h);
}

TimeNodes add_history_nodes(const ScanPlan& plan, const TimeNodes& pose, SpinHistory& h,
                            const VoxelPhysics& physics, double tol, double* max_deviation) {
  double worst = 0;
  auto note = [&](const Flips& f) { worst = std::max(worst, h.deviation(f, 0).max); };
  const int n = int(plan.lines.size());
  const Protocol& p = plan.protocol;
  TimeNodes out;
  out.next = pose.next;
  out.lines = {0};
  out.frame_line = {0};
  Flips fa, fb;
  h.flips(node_frame(plan, pose, 0, physics), fa);
  h.start(fa, p.start, p.dummy_trs);
  // Appends history nodes at frame line fl (segments by time) and sets their lines' shares.
  auto push = [&](int line, int fl, bool by_time) {
    const int prev = out.lines.back();
    out.lines.push_back(line);
    out.frame_line.push_back(fl);
    out.by_time.push_back(by_time ? 1 : 0);
    if (by_time)
      for (int l = prev + 1; l < line; ++l)
        out.next[size_t(l)] = double(l - prev) / double(line - prev);
  };
  note(fa);
  if (pose.lines.size() == 1) {  // one frame for the whole scan
    for (int line : place_in_run(h, fa, 0, n - 1, tol, false, false)) push(line, 0, true);
    note(fa);
    if (max_deviation) *max_deviation = worst;
    // The last line closes the last segment (by time: the deviation is below the tolerance).
    if (out.lines.size() > 1 && out.lines.back() != n - 1) push(n - 1, 0, true);
    return out;
  }
  for (size_t i = 0; i + 1 < pose.lines.size(); ++i) {
    const int a = pose.lines[i], b = pose.lines[i + 1];
    if (pose.frame_line[i + 1] == pose.frame_line[i])
      fb = fa;
    else
      h.flips(node_frame(plan, pose, i + 1, physics), fb);
    // The leading run held at node i (share 0), the trailing one at node i+1 (share 1).
    int e0 = a + 1;
    while (e0 < b && share_of(pose, i, e0) == 0) ++e0;
    int s1 = b;
    while (s1 - 1 >= e0 && share_of(pose, i, s1 - 1) == 1) --s1;
    // Leading: nodes inside (a, e0), and one at its last line e0 − 1 while the deviation there is
    // still above the tolerance (the pose segment then starts from that line's factor, not from
    // an earlier node's).
    if (e0 - 1 > a)
      for (int line : place_in_run(h, fa, a, e0 - 1, tol, false, false))
        push(line, pose.frame_line[i], true);
    h.hold(fa, 1);  // line e0 − 1's excitation: the state is at e0
    excite(pose, i, e0, s1, fa, fb, h);
    // Trailing: a node at its start when the deviation there is above the tolerance, then by time
    // to node i+1.
    const std::vector<int> trail = place_in_run(h, fb, s1, b, tol, true, true);
    for (int line : trail)
      if (line < b && line > out.lines.back())
        push(line, pose.frame_line[i + 1], out.frame_line.back() == pose.frame_line[i + 1]);
    // node i+1: by time from a trailing history node (same frame), else by pose.
    push(b, pose.frame_line[i + 1], out.frame_line.back() == pose.frame_line[i + 1]);
    note(fb);
    std::swap(fa, fb);
  }
  if (max_deviation) *max_deviation = worst;
  return out;
}

}  // namespace pmc::seqsim::detail
