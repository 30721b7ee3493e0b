// The registration result as the JSON contract of `pmcsim register --json`.
#include <cstdio>
#include <fstream>

#include <nlohmann/json.hpp>

#include "pmc/core/error.hpp"
#include "pmc/recon/register.hpp"

namespace pmc::recon {

std::string registration_json(const RegistrationResult& r, RegistrationMode mode) {
  const auto& q = r.rotation.quaternion_wxyz;  // already w-first
  nlohmann::json j;
  j["angle_deg"] = r.rotation.angle_deg;
  j["axis"] = {r.rotation.axis.x(), r.rotation.axis.y(), r.rotation.axis.z()};
  j["quaternion"] = {q[0], q[1], q[2], q[3]};
  j["translation_mm"] = {r.translation_mm.x(), r.translation_mm.y(), r.translation_mm.z()};
  j["frame"] = "scanner";
  j["convention"] = "x_moving = R*x_fixed + t";
  j["mode"] = mode == RegistrationMode::kRigid ? "rigid" : "translation";
  j["iterations"] = r.iterations;
  j["final_metric"] = r.final_metric;
  j["stop_condition"] = r.stop_condition;
  return j.dump(2) + "\n";
}

void write_registration_json(const RegistrationResult& r, RegistrationMode mode,
                             const std::string& path) {
  const std::string partial = path + ".partial";
  {
    std::ofstream out(partial, std::ios::binary | std::ios::trunc);
    out << registration_json(r, mode);
    out.flush();
    if (!out) throw runtime_failure("register: cannot write " + partial);
  }
  if (std::rename(partial.c_str(), path.c_str()) != 0)
    throw runtime_failure("register: cannot rename " + partial + " to " + path);
}

}  // namespace pmc::recon
