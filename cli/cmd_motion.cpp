// pmcsim motion: list the built-in motion scenarios or write one as a motion CSV.
#include <unistd.h>

#include <filesystem>
#include <iostream>

#include "command.hpp"
#include "pmc/core/error.hpp"
#include "pmc/phantoms/motion.hpp"

namespace {

namespace pp = pmc::phantoms;

constexpr const char* kUsage =
    "usage: pmcsim motion --list\n"
    "       pmcsim motion NAME [--duration-s T] [--seed N] [-o FILE.csv]\n"
    "Writes scenario NAME as t_s,qw,qx,qy,qz,dx_mm,dy_mm,dz_mm (scan time, quaternion w-first,\n"
    "rotation about the '# centre_mm=' pivot). --duration-s scales the scenario's timing to a scan "
    "of\n"
    "T seconds (default: the scenario's nominal scan length); --seed picks the tremor/move draws\n"
    "(default 1); -o defaults to NAME.csv. A bare `pmcsim motion` lists the scenarios.";

int list() {
  for (const auto& n : pp::scenario_names())
    std::cout << n << std::string(n.size() < 16 ? 16 - n.size() : 1, ' ')
              << pp::scenario_description(n) << "\n";
  return 0;
}

int run_motion(pmc::cli::Args& args) {
  const bool want_list = args.flag("--list");
  const auto duration = args.get("--duration-s");
  const long seed = args.get_int("--seed", 1);
  const auto out_opt = args.get("-o");
  const double duration_s = args.get_double("--duration-s", 0.0);
  args.finish();
  if (args.positionals().size() > 1)
    throw pmc::bad_input("motion: expected one scenario NAME, got " +
                         std::to_string(args.positionals().size()));
  if (want_list || args.positionals().empty()) return list();
  const std::string name = args.positionals()[0];
  if (seed < 0 || seed > 4294967295L)
    throw pmc::bad_input("motion: --seed=" + std::to_string(seed) + " must be in 0..2^32-1");
  const double t = duration ? duration_s : pp::scenario_nominal_duration_s(name);
  if (!(t > 0) || t > 86400)
    throw pmc::bad_input("motion: --duration-s=" + std::to_string(t) + " must be in (0, 86400]");
  const std::string out = out_opt.value_or(name + ".csv");
  std::filesystem::path dir = std::filesystem::path(out).parent_path();
  if (dir.empty()) dir = ".";
  if (!std::filesystem::is_directory(dir) || ::access(dir.c_str(), W_OK) != 0)
    throw pmc::bad_input("motion: output " + out + ": directory " + dir.string() +
                         " does not exist or is not writable");
  const pp::Trajectory traj = pp::make_scenario(name, t, unsigned(seed));
  pp::write_motion_csv(traj, out);
  std::cout << "wrote " << out << " (" << name << ", " << traj.samples().size() << " samples, " << t
            << " s)\n";
  return 0;
}

}  // namespace

PMC_REGISTER_COMMAND("motion", "list or write the built-in motion scenarios (CSV)", kUsage,
                     {"--list"}, run_motion);
