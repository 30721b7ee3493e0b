#include <cmath>
#include <sstream>

#include "pmc/core/error.hpp"
#include "pmc/seqsim/engine.hpp"

namespace pmc::seqsim {

Effects Effects::all() {
  Effects e;
  e.coils = e.b0 = e.b1 = e.slab = e.noise = e.t2star = e.spinhistory = true;
  return e;
}

Effects Effects::none() { return Effects{}; }

Effects Effects::parse(const std::string& spec) {
  if (spec == "all") return all();
  if (spec == "none") return none();
  Effects e;
  std::stringstream in(spec);
  std::string item;
  while (std::getline(in, item, ',')) {
    if (item == "all") {  // "all,gradnl": the defaults plus the opt-in effect
      const bool gradnl = e.gradnl;
      e = all();
      e.gradnl = gradnl;
    } else if (item == "coils")
      e.coils = true;
    else if (item == "b0")
      e.b0 = true;
    else if (item == "b1")
      e.b1 = true;
    else if (item == "slab")
      e.slab = true;
    else if (item == "noise")
      e.noise = true;
    else if (item == "t2star")
      e.t2star = true;
    else if (item == "gradnl")
      e.gradnl = true;
    else if (item == "spinhistory")
      e.spinhistory = true;
    else
      throw bad_input("effects: '" + item + "' in '" + spec +
                      "' is not an effect (expected all, none or a list of "
                      "all,coils,b0,b1,slab,noise,t2star,gradnl,spinhistory)");
  }
  return e;
}

std::string Effects::str() const {
  std::string s;
  auto add = [&](bool on, const char* name) {
    if (!on) return;
    if (!s.empty()) s += ',';
    s += name;
  };
  add(coils, "coils");
  add(b0, "b0");
  add(b1, "b1");
  add(slab, "slab");
  add(noise, "noise");
  add(t2star, "t2star");
  add(gradnl, "gradnl");
  add(spinhistory, "spinhistory");
  return s.empty() ? "none" : s;
}

unsigned Effects::depends() const {
  // coils, b1, b0 (shim and the orientation of B0), gradnl: where the voxel is in the scanner.
  // slab: its position along the slab-select direction, which the sequence rotates with G.
  // t2star: the decay along the readout. spinhistory: the voxel's flips at every earlier
  // excitation (through b1 and slab, which add their own dependences).
  unsigned d = 0;
  if (coils || b0 || b1 || gradnl) d |= kDependsPose;
  if (slab) d |= kDependsPose | kDependsGradientFrame;
  if (t2star || b0) d |= kDependsReadoutTime;
  if (spinhistory) d |= kDependsHistory;
  return d;
}

double steady_state_signal(const phantoms::Tissue& t, const Protocol& p, double b1_scale) {
  if (t.pd == 0 || t.t1_ms <= 0) return 0;
  const double a = p.flip_deg * M_PI / 180 * b1_scale, e1 = std::exp(-p.tr_ms / t.t1_ms);
  const double e2 = t.t2star_ms > 0 ? std::exp(-p.te_ms / t.t2star_ms) : 1.0;
  return t.pd * std::sin(a) * (1 - e1) / (1 - std::cos(a) * e1) * e2;
}

std::vector<double> steady_state_values(const phantoms::Phantom& ph, const Protocol& p) {
  std::vector<double> v;
  for (const auto& t : ph.tissues) v.push_back(steady_state_signal(t, p));
  return v;
}

double noise_sd_for_snr(const Protocol& p, double mean_signal, double snr) {
  // Unnormalised inverse DFT over Nk samples at Δk = 1/FOV: a continuous object m appears as
  // m·V (V = oversampled FOV volume); complex noise of E|n|² = σ² appears with E|·|² = σ²·Nk, and
  // the combined magnitude at high SNR fluctuates with SD σ·sqrt(Nk/2).
  const Eigen::Vector3d fov = p.fov_mm();
  const double volume = p.readout_oversampling * fov.x() * fov.y() * fov.z();
  const double nk = double(p.n_readout()) * p.matrix[1] * p.matrix[2];
  return mean_signal * volume / (snr * std::sqrt(nk / 2));
}

}  // namespace pmc::seqsim
