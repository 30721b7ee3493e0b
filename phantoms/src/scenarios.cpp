// Built-in motion scenarios (see docs/phantoms.md for each one's design).
#include <string>

#include "pmc/error.hpp"
#include "pmc/phantoms/motion.hpp"

namespace pmc::phantoms {

std::vector<std::string> scenario_names() { return {"stationary"}; }

Trajectory make_scenario(const std::string& name, double duration_s, unsigned seed) {
  (void)seed;
  if (!(duration_s > 0)) throw bad_input("motion: duration_s=" + std::to_string(duration_s) + " must be > 0");
  if (name == "stationary") return Trajectory({PoseSample{0.0, {}}, PoseSample{duration_s, {}}});
  std::string known;
  for (const auto& n : scenario_names()) known += (known.empty() ? "" : "|") + n;
  throw bad_input("motion: unknown scenario '" + name + "', expected one of " + known);
}

}  // namespace pmc::phantoms
