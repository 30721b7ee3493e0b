#include <cstdio>
#include <iostream>

#include "reproduce.hpp"

namespace pmc::experiments {

void write_report(Context& ctx) {
  if (!ctx.summary.count("query_reply_ms")) {
    seqsim::QueryDelayModel d;
    char buf[96];
    std::snprintf(buf, sizeof buf, "%.2f (virtual clock: modelled mean round trip)", d.base_ms + d.jitter_mean_ms);
    ctx.summary["query_reply_ms"] = buf;
  }
  ctx.summary["packet_rate_hz"] = "300 (emulated device, 460800 baud)";
  ctx.summary["protocols"] = ctx.opt.quick ? "quick (CI-sized: quick protocol, effects noise+t2star only)"
                                           : "fig8 / fig9 presets, all default effects, time nodes 4 deg / 0.4 deg";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.1f", ctx.progress->elapsed_s());
  ctx.summary["wall_s"] = buf;
  std::string csv = "key,value\n";
  for (const auto& [k, v] : ctx.summary) csv += k + ",\"" + v + "\"\n";
  write_text_atomic(ctx.opt.out_dir + "/summary.csv", csv);
  run_python(ctx, "make_report.py", {ctx.opt.out_dir, "--paper-dir", ctx.opt.paper_dir});
}

}  // namespace pmc::experiments
