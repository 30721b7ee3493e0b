#include <cstdio>
#include <cstdlib>
#include <iostream>

#include "command.hpp"
#include "experiments/reproduce.hpp"
#include "pmc/error.hpp"

namespace {

const char* kUsage =
    "usage: pmcsim reproduce [fig8|table1|fig9|all] [--quick] [--out DIR] [--seed N] [--threads N]\n"
    "Reproduces the paper's Fig 8, Table I, Fig 9 and an ablation of the device's imperfections,\n"
    "each against the ground truth, and writes DIR/report.html (default: all into results/).\n"
    "--quick uses the `quick` protocol for every scan (CI-sized; the numbers are not the paper's).\n"
    "Files: DIR/table1.csv, table1.md, fig9_metrics.csv, ablation.csv, fig8/, fig9/, figures/, report.html";

int run_reproduce(pmc::cli::Args& args) {
  using namespace pmc::experiments;
  ReproduceOptions o;
  if (args.positionals().size() > 1) throw pmc::bad_input("reproduce: takes one target, got several");
  if (!args.positionals().empty()) o.what = args.positionals()[0];
  if (o.what != "fig8" && o.what != "table1" && o.what != "fig9" && o.what != "all")
    throw pmc::bad_input("reproduce: target " + o.what + " must be fig8, table1, fig9 or all");
  o.quick = args.flag("--quick");
  o.out_dir = args.get_or("--out", "results");
  const long seed = args.get_int("--seed", 1);
  o.threads = int(args.get_int("--threads", 2));
  args.finish();
  if (seed < 0) throw pmc::bad_input("reproduce: --seed=" + std::to_string(seed) + " must be >= 0");
  if (o.threads < 1 || o.threads > 64) throw pmc::bad_input("reproduce: --threads must be in 1..64");
  o.seed = std::uint64_t(seed);
  const char* scripts = std::getenv("PMCSIM_SCRIPTS_DIR");
  o.scripts_dir = scripts ? scripts : PMC_SOURCE_DIR "/scripts";
  o.paper_dir = PMC_SOURCE_DIR "/docs/paper";

  Context ctx;
  ctx.opt = o;
  ctx.phantom = pmc::phantoms::make_phantom("pineapple");
  const bool fig8 = o.what != "fig9", fig9 = o.what == "fig9" || o.what == "all";
  const bool ablation = o.what == "table1" || o.what == "all";
  Progress progress((fig8 ? 20.0 : 0.0) + (fig9 ? 12.0 : 0.0) + (ablation ? 10.0 : 0.0));
  ctx.progress = &progress;
  ensure_dir(o.out_dir);
  if (fig8) run_fig8(ctx);
  if (fig9) run_fig9(ctx);
  if (ablation) run_ablation(ctx);
  write_report(ctx);
  std::printf("reproduce: %s%s in %.1f s -> %s/report.html\n", o.what.c_str(), o.quick ? " (quick)" : "",
              progress.elapsed_s(), o.out_dir.c_str());
  for (const auto& [k, v] : ctx.summary) std::printf("  %s = %s\n", k.c_str(), v.c_str());
  return 0;
}

}  // namespace

PMC_REGISTER_COMMAND("reproduce", "reproduce the paper's Fig 8, Table I, Fig 9 (+ ablation, report.html)", kUsage,
                     {"--quick"}, run_reproduce);
