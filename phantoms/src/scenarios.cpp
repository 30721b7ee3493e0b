// Built-in motion scenarios (design and figures: docs/phantoms.md).
// fig8-*, fig9-* and through-slab timings scale with duration_s / nominal (the 8 s move of a
// 145.9 s scan stays at the same fraction of the scan); wobble, physio and tremor keep their
// physical frequencies.
#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <numbers>
#include <random>
#include <string>

#include "pmc/core/error.hpp"
#include "pmc/phantoms/motion.hpp"

namespace pmc::phantoms {
namespace {

using V = Eigen::Vector3d;
using Q = Eigen::Quaterniond;
constexpr double kDeg = std::numbers::pi / 180.0;
constexpr double kFig8NominalS = 145.9;
constexpr double kFig9NominalS = 54.7;
constexpr double kThroughSlabNominalS = 12.0;

Q about(const V& axis, double angle_deg) {
  return Q(Eigen::AngleAxisd(angle_deg * kDeg, axis.normalized()));
}

// Minimum-jerk profile: zero velocity and acceleration at both ends; peak rate 1.875·angle/T.
double min_jerk(double tau) {
  tau = std::clamp(tau, 0.0, 1.0);
  return tau * tau * tau * (10.0 + tau * (-15.0 + 6.0 * tau));
}

struct Move {
  double t0_s, duration_s;
  Q from, to;
};

// Orientation of a piecewise move/hold sequence starting at identity.
Q moves_at(const std::vector<Move>& moves, double t) {
  Q q = Q::Identity();
  for (const Move& m : moves) {
    if (t < m.t0_s) break;
    q = m.from.slerp(min_jerk((t - m.t0_s) / m.duration_s), m.to);
  }
  return q;
}

// Hand tremor: three seeded sinusoids at 4–8 Hz about random axes, ~0.06° each.
std::function<Q(double)> tremor(unsigned seed) {
  std::mt19937 rng(seed * 7919u + 17u);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> g(0.0, 1.0);
  struct Term {
    V axis;
    double f_hz, phase, amp_deg;
  };
  std::vector<Term> terms;
  for (int i = 0; i < 3; ++i) {
    const V axis = V(g(rng), g(rng), g(rng)).normalized();
    terms.push_back(
        {axis, 4.0 + 4.0 * u(rng), 2 * std::numbers::pi * u(rng), 0.05 + 0.03 * u(rng)});
  }
  return [terms](double t) {
    V w = V::Zero();
    for (const Term& term : terms)
      w += term.amp_deg * kDeg * std::sin(2 * std::numbers::pi * term.f_hz * t + term.phase) *
           term.axis;
    const double a = w.norm();
    return a > 0 ? Q(Eigen::AngleAxisd(a, w / a)) : Q::Identity();
  };
}

// Rows at most dt_s apart over [0, duration_s], the first at 0 and the last at duration_s.
Trajectory sample_poses(double duration_s, double dt_s,
                        const std::function<Pose(double)>& pose_of_t, const V& centre) {
  const int n = std::max(2, int(std::ceil(duration_s / dt_s)) + 1);
  std::vector<PoseSample> s;
  s.reserve(std::size_t(n));
  for (int i = 0; i < n; ++i) {
    const double t = duration_s * i / (n - 1);
    s.push_back({t, pose_of_t(t)});
  }
  return Trajectory(std::move(s), centre);
}

// Rotation only (d = 0).
Trajectory sample(double duration_s, double dt_s, const std::function<Q(double)>& q_of_t,
                  const V& centre) {
  auto pose = [&](double t) { return Pose{q_of_t(t).normalized(), V::Zero()}; };
  return sample_poses(duration_s, dt_s, pose, centre);
}

struct Fig8Test {
  double angle_deg;
  V axis;
  bool by_hand;
};

Trajectory fig8(int test, double duration_s, unsigned seed) {
  // Table I of the paper: angle and axis of each test (axes normalised here).
  static const Fig8Test kTests[5] = {{13.56, V(-0.064, 0.110, -0.992), true},
                                     {28.59, V(0.006, -0.193, 0.981), true},
                                     {28.46, V(-0.304, 0.359, -0.883), true},
                                     {4.08, V(-0.018, 1.0, 0.012), false},
                                     {14.96, V(0.004, -1.0, -0.011), false}};
  const Fig8Test& ft = kTests[test];
  const double scale = duration_s / kFig8NominalS;
  // ~8 s into the scan; a 1.5 s smooth move (hand moves a little slower, wobbler steps faster).
  const double move_s = (ft.by_hand ? 1.8 : 1.2) * scale;
  const std::vector<Move> moves{{8.0 * scale, move_s, Q::Identity(), about(ft.axis, ft.angle_deg)}};
  const auto shake = tremor(seed + unsigned(test));
  const bool hand = ft.by_hand;
  auto q = [&](double t) { return hand ? Q(shake(t) * moves_at(moves, t)) : moves_at(moves, t); };
  // 10 ms rows resolve the 4–8 Hz tremor and the move; without tremor rows every 50 ms suffice.
  const double dt = std::min(hand ? 0.01 : 0.05, move_s / 40.0);
  return sample(duration_s, dt, q, scenario_pivot_mm());
}

struct Fig9Level {
  int n_large;
  double large_deg;
  int n_small;
  double small_lo_deg, small_hi_deg;
  double peak_rate_dps;
  double max_total_deg;  // keeps the pineapple inside the phase FOV and the slab
};

// Moves from orientation to orientation about random axes, held between moves, inside a cone of
// max_total_deg around the reference.
std::vector<Move> fig9_moves(const Fig9Level& lv, double scale, unsigned seed) {
  std::mt19937 rng(seed * 104729u + 3u);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<double> angles;
  angles.reserve(std::size_t(std::max(0, lv.n_large + lv.n_small)));
  for (int i = 0; i < lv.n_large; ++i) angles.push_back(lv.large_deg * (0.9 + 0.2 * u(rng)));
  for (int i = 0; i < lv.n_small; ++i)
    angles.push_back(lv.small_lo_deg + (lv.small_hi_deg - lv.small_lo_deg) * u(rng));
  std::shuffle(angles.begin(), angles.end(), rng);
  double moving_s = 0;
  for (double a : angles) moving_s += 1.875 * a / lv.peak_rate_dps;
  const double window_s = 50.0, t_begin_s = 2.0;
  const double hold_s = std::max(0.0, window_s - moving_s) / double(angles.size());
  std::vector<Move> moves;
  Q q = Q::Identity();
  double t = t_begin_s;
  for (double a : angles) {
    Q next = q;
    for (int attempt = 0; attempt < 200; ++attempt) {
      next = about(V(g(rng), g(rng), g(rng)), a) * q;
      if (next.angularDistance(Q::Identity()) <= lv.max_total_deg * kDeg) break;
      if (attempt == 199) {  // head back towards the reference
        const Eigen::AngleAxisd back(q.conjugate());
        next = about(back.axis(), a) * q;
      }
    }
    const double dur = 1.875 * a / lv.peak_rate_dps;
    moves.push_back({t * scale, dur * scale, q, next});
    q = next;
    t += dur + hold_s * (0.5 + u(rng));
  }
  return moves;
}

Trajectory fig9(const Fig9Level& lv, double duration_s, unsigned seed) {
  const double scale = duration_s / kFig9NominalS;
  const auto moves = fig9_moves(lv, scale, seed);
  return sample(
      duration_s, 0.01 * scale, [&](double t) { return moves_at(moves, t); }, scenario_pivot_mm());
}

// ±15° about one oblique, mostly-Z axis; 20 dps peak: f = 20 / (2π·15) Hz.
Trajectory wobble(double duration_s) {
  const double f_hz = 20.0 / (2 * std::numbers::pi * 15.0);
  const V axis = V(0.2, 0.3, 0.93).normalized();
  return sample(
      duration_s, 0.02,
      [&](double t) { return about(axis, 15.0 * std::sin(2 * std::numbers::pi * f_hz * t)); },
      scenario_pivot_mm());
}

// ±15° at 0.2 Hz about (1,1,1)/√3 (the wobbler's amplitude about an axis no gradient follows):
// the case whose cost grows with its path under a node per 3° of travel.
Trajectory wobble_oblique(double duration_s) {
  const V axis = V(1, 1, 1).normalized();
  return sample(
      duration_s, 0.02,
      [&](double t) { return about(axis, 15.0 * std::sin(2 * std::numbers::pi * 0.2 * t)); },
      scenario_pivot_mm());
}

// Respiratory 0.25 Hz (±0.057°) and cardiac 1 Hz with a harmonic (±0.025°): ~0.14° peak to peak.
Trajectory physio(double duration_s, unsigned seed) {
  std::mt19937 rng(seed * 31u + 5u);
  std::uniform_real_distribution<double> u(0.0, 2 * std::numbers::pi);
  const double p1 = u(rng), p2 = u(rng), p3 = u(rng);
  const V resp_axis = V(1, 0, 0.3).normalized(), card_axis = V(1, 0.3, 0).normalized();
  auto q = [&](double t) {
    const double w = 2 * std::numbers::pi * t;
    const double resp = 0.057 * std::sin(0.25 * w + p1);
    const double card = 0.025 * (std::sin(1.0 * w + p2) + 0.3 * std::sin(2.0 * w + p3)) / 1.3;
    const V rv = (resp * resp_axis + card * card_axis) * kDeg;
    const double a = rv.norm();
    return a > 0 ? Q(Eigen::AngleAxisd(a, rv / a)) : Q::Identity();
  };
  return sample(duration_s, 0.02, q, scenario_pivot_mm());
}

// Through the slab edges, nominal 12 s: still to 2 s; a 10 mm minimum-jerk translation along
// scanner +z (the slab axis) over 2–2.5 s, held to 4.5 s, back over 4.5–5 s; still to 7 s; a 10°
// nod about scanner x over 7–7.5 s, held to 9.5 s, back over 9.5–10 s; still to the end.
Trajectory through_slab(double duration_s) {
  const double scale = duration_s / kThroughSlabNominalS, move_s = 0.5 * scale;
  const Q nod = about(V::UnitX(), 10.0);
  const std::vector<Move> nods{{7.0 * scale, move_s, Q::Identity(), nod},
                               {9.5 * scale, move_s, nod, Q::Identity()}};
  auto dz_mm = [&](double t) {
    return 10.0 * (min_jerk((t - 2.0 * scale) / move_s) - min_jerk((t - 4.5 * scale) / move_s));
  };
  auto pose = [&](double t) { return Pose{moves_at(nods, t).normalized(), V(0, 0, dz_mm(t))}; };
  return sample_poses(duration_s, 0.01 * scale, pose, scenario_pivot_mm());
}

const std::map<std::string, Fig9Level>& fig9_levels() {
  static const std::map<std::string, Fig9Level> levels{
      {"fig9-mild", {3, 3.0, 6, 1.0, 2.0, 5.0, 5.0}},
      {"fig9-moderate", {8, 6.0, 12, 2.0, 3.0, 10.0, 10.0}},
      {"fig9-strong", {16, 8.0, 24, 3.0, 4.0, 15.0, 12.0}},
      {"fig9-severe", {26, 10.0, 40, 3.0, 5.0, 20.0, 15.0}},
  };
  return levels;
}

[[noreturn]] void unknown(const std::string& name) {
  std::string known;
  for (const auto& n : scenario_names()) known += (known.empty() ? "" : "|") + n;
  throw bad_input("motion: unknown scenario '" + name + "', expected one of " + known);
}

}  // namespace

std::vector<std::string> scenario_names() {
  return {"stationary", "fig8-test0",     "fig8-test1",    "fig8-test2",  "fig8-test3",
          "fig8-test4", "fig9-mild",      "fig9-moderate", "fig9-strong", "fig9-severe",
          "wobble",     "wobble-oblique", "physio",        "through-slab"};
}

double scenario_nominal_duration_s(const std::string& name) {
  if (name.rfind("fig8-test", 0) == 0 && name.size() == 10 && name[9] >= '0' && name[9] <= '4')
    return kFig8NominalS;
  if (name == "through-slab") return kThroughSlabNominalS;
  for (const auto& n : scenario_names())
    if (n == name) return kFig9NominalS;
  unknown(name);
}

std::string scenario_description(const std::string& name) {
  static const std::map<std::string, std::string> d{
      {"stationary", "no motion"},
      {"fig8-test0", "13.56 deg about (-0.064,0.110,-0.992) at ~8 s of 145.9 s, by hand (tremor)"},
      {"fig8-test1", "28.59 deg about (0.006,-0.193,0.981) at ~8 s of 145.9 s, by hand (tremor)"},
      {"fig8-test2", "28.46 deg about (-0.304,0.359,-0.883) at ~8 s of 145.9 s, by hand (tremor)"},
      {"fig8-test3", "4.08 deg about (-0.018,1,0.012) at ~8 s of 145.9 s, wobbler"},
      {"fig8-test4", "14.96 deg about (0.004,-1,-0.011) at ~8 s of 145.9 s, wobbler"},
      {"fig9-mild", "3 changes of ~3 deg and 6 of 1-2 deg in 50 s, 5 dps peak"},
      {"fig9-moderate", "8 changes of ~6 deg and 12 of 2-3 deg in 50 s, 10 dps peak"},
      {"fig9-strong", "16 changes of ~8 deg and 24 of 3-4 deg in 50 s, 15 dps peak"},
      {"fig9-severe", "26 changes of ~10 deg and 40 of 3-5 deg in 50 s, 20 dps peak"},
      {"wobble", "+-15 deg sinusoid about one oblique axis, 20 dps peak"},
      {"wobble-oblique", "+-15 deg sinusoid at 0.2 Hz about (1,1,1)/sqrt(3), 18.8 dps peak"},
      {"physio", "respiratory 0.25 Hz + cardiac 1 Hz, ~0.14 deg peak to peak"},
      {"through-slab",
       "10 mm along z (the slab axis) and back, then a 10 deg nod about x and back, in 12 s"},
  };
  const auto it = d.find(name);
  if (it == d.end()) unknown(name);
  return it->second;
}

Trajectory make_scenario(const std::string& name, double duration_s, unsigned seed) {
  if (!(duration_s > 0) || !std::isfinite(duration_s))
    throw bad_input("motion: duration_s=" + std::to_string(duration_s) + " must be > 0");
  if (name == "stationary") return Trajectory({PoseSample{0.0, {}}, PoseSample{duration_s, {}}});
  if (name.rfind("fig8-test", 0) == 0 && name.size() == 10 && name[9] >= '0' && name[9] <= '4')
    return fig8(name[9] - '0', duration_s, seed);
  if (const auto it = fig9_levels().find(name); it != fig9_levels().end())
    return fig9(it->second, duration_s, seed);
  if (name == "wobble") return wobble(duration_s);
  if (name == "wobble-oblique") return wobble_oblique(duration_s);
  if (name == "physio") return physio(duration_s, seed);
  if (name == "through-slab") return through_slab(duration_s);
  unknown(name);
}

}  // namespace pmc::phantoms
