// spin_history.csv: what spin history adds to a corrected scan, the effect prospective correction
// cannot remove. Two cases, each simulated with spin history on and off, each against its own
// stationary scan (docs/reproduce.md, "What a run computes"): Fig 9 moderate (the fig9 protocol:
// the slab covers the object, so only B1⁺ changes the flips) and the through-slab scenario on the
// thin-slab protocol (80 mm slab, a 10 mm translation along it that rotation-only correction
// leaves, then a 10° nod), corrected with the true rotation.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <memory>

#include "pmc/recon/compare.hpp"
#include "reproduce.hpp"

namespace pmc::experiments {

namespace {

struct Case {
  const char* name;
  const char* motion;
  double slab_mm;  // 0: the protocol's own
};
constexpr std::array<Case, 2> kCases{
    {{"fig9-moderate", "fig9-moderate", 0.0}, {"through-slab", "through-slab", 80.0}}};
const char* const kKinds[2] = {"stationary", "corrected"};

std::string label_of(const Case& c, bool on, int kind) {
  return std::string("spin history ") + c.name + (on ? " on " : " off ") + kKinds[kind];
}

seqsim::Protocol protocol_of(const Context& ctx, const Case& c) {
  seqsim::Protocol p = fig9_protocol(ctx.opt);
  if (c.slab_mm > 0) {
    p.slab_mm = c.slab_mm;
    p.name += "-thin-slab";
  }
  return p;
}

// The effects of a case: the run's, with the flip's scanner-frame factors (b1, slab) and spin
// history on or off.
seqsim::Effects effects_of(seqsim::Effects e, bool on) {
  e.b1 = e.slab = true;
  e.spinhistory = on;
  return e;
}

// The largest change of an object point's slab coordinate over the scan: the 8 corners of the
// phantom's box at every line's pose and slab normal, against the first line's.
double slab_displacement_mm(const ScanResult& r, const phantoms::Phantom& ph) {
  const Eigen::AlignedBox3d box = ph.bounds_mm();
  const auto& lines = r.plan.lines;
  if (lines.empty()) return 0;
  auto coordinate = [&](const seqsim::LinePlan& l, const Eigen::Vector3d& x) {
    const Eigen::Matrix3d A = l.pose.q_scanner_from_object.normalized().toRotationMatrix();
    const Eigen::Vector3d x_s = A * (x - r.plan.centre_mm) + r.plan.centre_mm + l.pose.d_mm;
    return l.G.col(2).dot(x_s);
  };
  double worst = 0;
  for (int c = 0; c < 8; ++c) {
    const Eigen::Vector3d x = box.corner(Eigen::AlignedBox3d::CornerType(c));
    const double z0 = coordinate(lines.front(), x);
    for (const auto& l : lines) worst = std::max(worst, std::abs(coordinate(l, x) - z0));
  }
  return worst;
}

}  // namespace

std::vector<PlannedScan> spin_history_scans(const Context& ctx) {
  std::vector<PlannedScan> out;
  for (const Case& c : kCases) {
    const seqsim::Protocol p = protocol_of(ctx, c);
    const auto motion =
        phantoms::make_scenario(c.motion, p.scan_duration_s(), unsigned(ctx.opt.seed));
    for (bool on : {true, false})
      for (int kind = 0; kind < 2; ++kind) {
        ScanSpec s =
            base_spec(ctx, p, kind == 0 ? held_pose(motion, 0.0) : motion, Correction::kTruth);
        s.engine.physics.effects = effects_of(s.engine.physics.effects, on);
        s.noise_role =
            std::string("spin-history/") + c.name + (on ? "/on/" : "/off/") + kKinds[kind];
        // One fine grid per case: on and off, stationary and corrected differ by physics only.
        out.push_back({label_of(c, on, kind), s, std::string("spin history ") + c.name});
      }
  }
  return out;
}

void run_spin_history(Context& ctx) {
  std::string csv =
      "case,spin_history,nrmse_object,nrmse_edge_bands,edge_band_voxels,slab_mm,"
      "slab_displacement_mm,history_nodes,history_max_deviation\n";
  std::vector<std::string> rows(kCases.size() * 2);
  WorkerDrain drain{ctx};
  for (std::size_t ci = 0; ci < kCases.size(); ++ci) {
    const Case& c = kCases[ci];
    const seqsim::Protocol p = protocol_of(ctx, c);
    for (int o = 0; o < 2; ++o) {
      const bool on = o == 0;
      auto r = std::make_shared<std::array<ScanResult, 2>>();
      seqsim::EngineStats stats;
      for (int kind = 0; kind < 2; ++kind) {
        const std::string label = label_of(c, on, kind);
        (*r)[size_t(kind)] = ctx.scans->run(label, ctx.phantom, [&](double f) {
          ctx.progress->partial(label + " scan", f * ctx.scans->units(label));
        });
        ctx.progress->step(label + " scan", ctx.scans->units(label));
        for (const ScanRecord& rec : ctx.scans->records())
          if (rec.label == label && kind == 1) stats = rec.stats;
      }
      const double disp = slab_displacement_mm((*r)[1], ctx.phantom);
      post_task(ctx, [&ctx, &rows, r, ci, o, c, p, disp, stats, on] {
        const ScanResult &stat = (*r)[0], &corr = (*r)[1];
        const auto mask = comparison_mask(stat);
        // The slab-edge bands: object voxels whose scanner z at the reference pose lies within the
        // displacement plus one partition of an edge (±slab/2).
        std::vector<unsigned char> bands(mask.size(), 0);
        std::size_t n_bands = 0;
        const recon::Image3& img = stat.image;
        const double reach = disp + p.voxel_mm.z();
        for (int k = 0; k < img.n[2]; ++k)
          for (int j = 0; j < img.n[1]; ++j)
            for (int i = 0; i < img.n[0]; ++i) {
              const std::size_t v = img.index(i, j, k);
              const double edge =
                  std::abs(std::abs(img.position_mm(i, j, k).z()) - 0.5 * p.slab_mm);
              if (mask[v] && edge <= reach) bands[v] = 1, ++n_bands;
            }
        const auto whole = compare_masked(corr.image, stat.image, mask);
        const double edge_nrmse =
            n_bands > 0 ? compare_masked(corr.image, stat.image, bands).nrmse : 0.0;
        char buf[320];
        std::snprintf(buf, sizeof buf, "%s,%s,%.5f,%.5f,%zu,%.1f,%.2f,%d,%.3g\n", c.name,
                      on ? "on" : "off", whole.nrmse, edge_nrmse, n_bands, p.slab_mm, disp,
                      stats.history_nodes, stats.history_max_deviation);
        rows[ci * 2 + std::size_t(o)] = buf;
      });
    }
  }
  if (ctx.worker) ctx.worker->wait();
  for (const auto& row : rows) csv += row;
  write_text_atomic(ctx.opt.out_dir + "/spin_history.csv", csv);
}

}  // namespace pmc::experiments
