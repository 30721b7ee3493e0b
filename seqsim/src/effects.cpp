#include <cmath>
#include <sstream>

#include "effect_units.hpp"
#include "pmc/core/error.hpp"
#include "pmc/seqsim/engine.hpp"

namespace pmc::seqsim {

// Every word, flag, default and dependence comes from the units (effect_units.hpp).
Effects Effects::all() {
  Effects e;
  detail::for_each_unit([&](auto u) { e.*decltype(u)::flag = decltype(u)::in_all; });
  return e;
}

Effects Effects::none() { return Effects{}; }

std::string Effects::names() {
  std::string s;
  detail::for_each_unit([&](auto u) {
    if (!s.empty()) s += ',';
    s += decltype(u)::name;
  });
  return s;
}

Effects Effects::parse(const std::string& spec) {
  if (spec == "all") return all();
  if (spec == "none") return none();
  Effects e;
  std::stringstream in(spec);
  std::string item;
  while (std::getline(in, item, ',')) {
    if (item == "all") {  // "all,gradnl": the defaults plus the opt-in effects named
      const Effects before = e;
      e = all();
      detail::for_each_unit([&](auto u) {
        using U = decltype(u);
        if (before.*U::flag) e.*U::flag = true;
      });
      continue;
    }
    bool known = false;
    detail::for_each_unit([&](auto u) {
      using U = decltype(u);
      if (item == U::name) e.*U::flag = known = true;
    });
    if (!known)
      throw bad_input("effects: '" + item + "' in '" + spec +
                      "' is not an effect (expected all, none or a list of " + names() + ")");
  }
  return e;
}

std::string Effects::str() const {
  std::string s;
  detail::for_each_unit([&](auto u) {
    using U = decltype(u);
    if (!(this->*U::flag)) return;
    if (!s.empty()) s += ',';
    s += U::name;
  });
  return s.empty() ? "none" : s;
}

unsigned Effects::depends() const {
  unsigned d = 0;
  detail::for_each_unit([&](auto u) {
    using U = decltype(u);
    if (this->*U::flag) d |= U::depends;
  });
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
