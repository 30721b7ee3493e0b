#include <chrono>
#include <cstdio>
#include <iostream>
#include <sstream>

#include "command.hpp"
#include "pmc/error.hpp"
#include "pmc/phantoms/motion.hpp"
#include "pmc/phantoms/phantom.hpp"
#include "pmc/phantoms/scanner.hpp"
#include "pmc/seqsim/engine.hpp"
#include "experiments/scan_source.hpp"
#include "pmc/seqsim/raw_writer.hpp"
#include "pmc/seqsim/scan_log.hpp"

namespace {

const char* kUsage =
    "usage: pmcsim scan [--protocol fig8|fig9|quick|FILE.toml] [--phantom NAME] [--motion NAME|FILE.csv]\n"
    "                   [--correction none|truth|FILE.csv] [--coils N] [--snr X] [--effects all|none|LIST]\n"
    "                   [--seed N] [--threads N] -o RAW.h5\n"
    "Simulates a 3D RF-spoiled GRE of a moving phantom and writes ISMRMRD raw data.\n"
    "Defaults: --protocol quick --phantom pineapple --motion stationary --correction truth --coils 8\n"
    "          --snr 40 --effects all (= coils,b0,b1,slab,noise,t2star; gradnl is opt-in) --seed 1\n"
    "          --threads 2 -o scan.h5\n"
    "Closed loop (issue 5): --correction tracker [--clock virtual|realtime] [--tracker ADDR:PORT]\n"
    "          [--epoch-unix-s T] [--imperfections all|calibratable|none] [--miss-policy hold|reference|abort]\n"
    "          [--query-offset-ms X] [--log SCANLOG.csv]. virtual (default) runs device, link, tracker parser,\n"
    "          store and protocol on the scan's clock in-process; realtime queries a running `pmcsim tracker`\n"
    "          on the TR grid. The last stdout line is the scan summary (trs= misses= age_... err_... delay_fit_ms=).\n"
    "--effects LIST: comma list of coils,b0,b1,slab,noise,t2star,gradnl (the effects that are on).\n"
    "--snr: mean flesh signal / noise SD of the stationary combined magnitude image.";

pmc::phantoms::Trajectory load_motion(const std::string& spec, double duration_s, unsigned seed) {
  if (spec.size() > 4 && spec.substr(spec.size() - 4) == ".csv") return pmc::phantoms::read_motion_csv(spec);
  return pmc::phantoms::make_scenario(spec, duration_s, seed);
}

int run_scan(pmc::cli::Args& args) {
  using namespace pmc;
  const auto t0 = std::chrono::steady_clock::now();
  const std::string out = args.get_or("-o", "scan.h5");
  const std::string protocol_spec = args.get_or("--protocol", "quick");
  const std::string phantom_name = args.get_or("--phantom", "pineapple");
  const std::string motion_spec = args.get_or("--motion", "stationary");
  const std::string correction = args.get_or("--correction", "truth");
  seqsim::EngineOptions opt;
  opt.effects = seqsim::Effects::parse(args.get_or("--effects", "all"));
  opt.n_coils = int(args.get_int("--coils", 8));
  opt.snr = args.get_double("--snr", 40);
  const long seed = args.get_int("--seed", 1);
  pmc::experiments::SourceRequest req;
  req.correction = correction;
  req.clock = args.get_or("--clock", "virtual");
  req.tracker_endpoint = args.get_or("--tracker", "");
  if (args.get("--epoch-unix-s")) req.epoch_unix_s = args.get_double("--epoch-unix-s", 0);
  req.imperfections = args.get_or("--imperfections", "all");
  req.miss_policy = args.get_or("--miss-policy", "hold");
  req.query_offset_ms = args.get_double("--query-offset-ms", 0);
  const std::string log_path = args.get_or("--log", "");
  opt.threads = int(args.get_int("--threads", 2));
  args.finish();
  if (opt.n_coils < 1 || opt.n_coils > 32) throw bad_input("--coils=" + std::to_string(opt.n_coils) + " must be in 1..32");
  if (!(opt.snr > 0)) throw bad_input("--snr=" + std::to_string(opt.snr) + " must be > 0");
  if (seed < 0) throw bad_input("--seed=" + std::to_string(seed) + " must be >= 0");
  if (opt.threads < 1 || opt.threads > 64) throw bad_input("--threads=" + std::to_string(opt.threads) + " must be in 1..64");
  opt.seed = std::uint64_t(seed);
  opt.progress = [](const std::string& s) { std::cerr << s << "\n"; };

  const seqsim::Protocol protocol = seqsim::resolve_protocol(protocol_spec);
  const phantoms::Phantom phantom = phantoms::make_phantom(phantom_name);
  const phantoms::Trajectory motion = load_motion(motion_spec, protocol.scan_duration_s(), unsigned(seed));
  req.seed = std::uint64_t(seed);
  seqsim::check_writable(out);
  auto choice = pmc::experiments::make_scan_source(req, protocol, motion,
                                                   phantoms::ScannerGeometry::defaults(std::max(opt.n_coils, 1)));
  auto& source = choice.source;
  const phantoms::ScannerGeometry& scanner = choice.scanner;

  std::cerr << "scan: " << protocol.name << ", " << protocol.n_lines() << " lines x " << protocol.n_readout()
            << " samples, phantom " << phantom_name << ", motion " << motion_spec << ", correction "
            << source->name() << ", effects " << opt.effects.str() << "\n";
  const seqsim::ScanPlan plan = seqsim::plan_scan(protocol, motion, *source);
  const auto log_rows = seqsim::build_scan_log(plan, choice.records(), choice.status);
  const auto summary = seqsim::summarize_scan_log(log_rows, motion);
  seqsim::EngineStats stats;
  const seqsim::KSpace ks = seqsim::simulate(plan, phantom, scanner, opt, &stats);
  seqsim::RawInfo info{phantom_name, motion_spec, correction, opt.effects.str(), opt.seed,
                       opt.effects.noise ? opt.snr : 0.0, Eigen::Vector3d::Zero()};
  seqsim::write_ismrmrd(out, plan, ks, info);
  if (!log_path.empty()) seqsim::write_scan_log(log_path, log_rows, summary);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("scan: protocol=%s lines=%d samples=%d coils=%d effects=%s nodes=%d wall_s=%.2f out=%s\n",
              protocol.name.c_str(), ks.n_lines, ks.n_samples, ks.n_coils, opt.effects.str().c_str(), stats.n_nodes,
              wall, out.c_str());
  if (choice.virtual_tracker) {
    const auto& c = choice.virtual_tracker->parser_counters();
    std::printf("tracker: packets_good=%llu rejected=%llu resync_bytes=%llu lost=%llu\n",
                (unsigned long long)c.good, (unsigned long long)c.rejected, (unsigned long long)c.resync_bytes,
                (unsigned long long)c.lost);
  }
  if (choice.realtime_tracker) {
    const auto& st = choice.realtime_tracker->stats();
    std::printf("realtime: tr_grid_drift_max_ms=%.3f mean_ms=%.3f reconnects=%d no_data=%d\n", st.max_drift_ms,
                st.mean_drift_ms, st.reconnects, st.no_data);
  }
  std::printf("%s\n", summary.line().c_str());
  return 0;
}

}  // namespace

PMC_REGISTER_COMMAND("scan", "simulate a 3D GRE scan of a moving phantom -> ISMRMRD raw data", kUsage, {}, run_scan);
