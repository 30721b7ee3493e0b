#include <cstdio>
#include <iostream>

#include "provenance.hpp"
#include "reproduce.hpp"

namespace pmc::experiments {

namespace {

// What the scans ran with, overrides included (the report states it beside the numbers).
std::string protocols_text(const ReproduceOptions& o) {
  std::string s = o.quick ? "quick protocol (CI-sized)" : "fig8 / fig9 presets";
  s += ", effects " +
       (o.effects ? *o.effects : std::string(o.quick ? "noise,t2star" : "all (default)"));
  if (o.coils) s += ", " + std::to_string(*o.coils) + " coils";
  char buf[160];
  if (o.node_spacing_deg || o.node_tolerance_deg)
    std::snprintf(buf, sizeof buf, ", time nodes %g deg / %g deg",
                  o.node_spacing_deg.value_or(kNodes.spacing_deg),
                  o.node_tolerance_deg.value_or(kNodes.tolerance_deg));
  else
    std::snprintf(buf, sizeof buf,
                  ", time nodes %g deg / %g deg (Fig 9 strong, severe: %g deg / %g deg)",
                  kNodes.spacing_deg, kNodes.tolerance_deg, kCoarseNodes.spacing_deg,
                  kCoarseNodes.tolerance_deg);
  s += buf;
  if (o.readout_segments) s += ", " + std::to_string(*o.readout_segments) + " readout segments";
  s += ", one fine grid per Fig 9 level and for all Fig 8 initial + corrected scans";
  return s;
}

}  // namespace

void write_report(Context& ctx) {
  // The model's values (what the virtual clock uses), not measurements: the loop measured with
  // real processes is in the loop_* keys (loop_measure.cpp).
  {
    loop::QueryDelayModel d;
    if (ctx.opt.query_delays) d.recorded = ctx.opt.query_delays;
    char buf[160];
    std::snprintf(buf, sizeof buf, "%.2f (model: virtual clock's mean round trip, %s)", d.mean_ms(),
                  ctx.opt.query_delays ? "--query-delays file" : "data/query_delay_us.csv");
    ctx.summary["query_reply_ms"] = buf;
    std::snprintf(buf, sizeof buf, "%g (model: the emulated device's configured rate, %g baud)",
                  board::DeviceConfig::defaults(board::Imperfections::kAll).board.sample_rate_hz,
                  board::DeviceConfig{}.baud);
    ctx.summary["packet_rate_hz"] = buf;
  }
  ctx.summary["protocols"] = protocols_text(ctx.opt);
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.1f", ctx.progress->elapsed_s());
  ctx.summary["wall_s"] = buf;
  // Every key with its provenance (provenance.cpp): an unlabelled key is an internal error.
  auto quoted = [](const std::string& v) {
    std::string q = "\"";
    for (char c : v) q += c == '"' ? std::string("\"\"") : std::string(1, c);
    return q + "\"";
  };
  std::string csv = "key,value,provenance,source\n";
  for (const auto& [k, v] : ctx.summary) {
    const Origin o = summary_origin(k);
    csv += k + "," + quoted(v) + "," + o.provenance + "," + quoted(o.source) + "\n";
  }
  write_text_atomic(ctx.opt.out_dir + "/summary.csv", csv);
  write_model_parameters(ctx.opt.out_dir, ctx.opt);
  write_provenance(ctx.opt.out_dir);
  run_python(ctx, "make_report.py", {ctx.opt.out_dir, "--paper-dir", ctx.opt.paper_dir});
}

}  // namespace pmc::experiments

namespace pmc::experiments {

std::string plan_summary(const ScanRunner& scans, double other_cpu_s, int threads) {
  std::string s = scans.plan_table();
  int unique = 0, reused = 0, nodes = 0, shared = 0;
  double tr_loops = 0;
  for (const auto& r : scans.records()) {
    if (r.reuse_of >= 0)
      ++reused;
    else if (r.shares_with >= 0)
      ++shared;
    else
      ++unique, nodes += r.engine.nodes();
    tr_loops += r.tr_loop_cpu_s;
  }
  const double physics = scans.estimated_cpu_s(), total = physics + other_cpu_s + tr_loops;
  char buf[640];
  std::snprintf(buf, sizeof buf,
                "\n%d scans: %d simulated (%d time nodes in all), %d more computed at an earlier "
                "scan's time nodes "
                "(same poses), %d reused from an identical earlier scan.\n"
                "estimated CPU: physics %.0f s + TR loops %.1f s (measured) + registrations and "
                "ablation %.0f s "
                "= %.0f s; on %d idle cores ≈ %.1f min wall if the threads scale.\n",
                int(scans.records().size()), unique, nodes, shared, reused, physics, tr_loops,
                other_cpu_s, total, threads, total / std::max(1, threads) / 60.0);
  return s + buf;
}

}  // namespace pmc::experiments
