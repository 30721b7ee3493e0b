// Receiver noise from a counter-based generator: sample (line, coil, n) always draws the same
// numbers for a seed, whatever the thread count or schedule.
#include "noise.hpp"

#include <cmath>
#include <string>

#include "parallel.hpp"

namespace pmc::seqsim::detail {
namespace {

std::uint64_t mix(std::uint64_t z) {  // splitmix64 finaliser
  z += 0x9E3779B97F4A7C15ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

double uniform(std::uint64_t key) {
  return (double(mix(key) >> 11) + 0.5) * (1.0 / 9007199254740992.0);
}

}  // namespace

void add_noise(KSpace& ks, double sd, std::uint64_t seed, int n_lines) {
  const std::uint64_t base = mix(seed ^ 0x5EC5111Dull);
  const size_t per_line = size_t(ks.n_coils) * size_t(ks.n_samples);
  parallel_ranges(n_lines, 2, [&](int b, int e) {
    for (int l = b; l < e; ++l) {
      std::complex<float>* d = ks.line(l);
      for (size_t i = 0; i < per_line; ++i) {
        const std::uint64_t key = base + 2 * (size_t(l) * per_line + i);
        const double r = sd * std::sqrt(-std::log(uniform(key))), a = 2 * M_PI * uniform(key + 1);
        // E|n|² = sd²: each component has variance sd²/2.
        d[i] += std::complex<float>(float(r * std::cos(a)), float(r * std::sin(a)));
      }
    }
  });
}

}  // namespace pmc::seqsim::detail

namespace pmc::seqsim {

void add_receiver_noise(KSpace& ks, std::uint64_t noise_seed) {
  if (ks.noise_sd > 0) detail::add_noise(ks, ks.noise_sd, noise_seed, ks.n_lines_complete);
}

std::uint64_t noise_seed_for(std::uint64_t seed, const std::string& role) {
  std::uint64_t h = 1469598103934665603ull;  // FNV-1a
  for (unsigned char c : role) h = (h ^ c) * 1099511628211ull;
  return detail::mix(detail::mix(seed) ^ h);
}

}  // namespace pmc::seqsim

namespace pmc::seqsim::detail {

double mean_flesh_signal(const VoxelPhysics& physics, const phantoms::Phantom& phantom,
                         const PoseFrame& f) {
  const FineObject& obj = physics.object();
  const int flesh = phantom.label_of("flesh");
  double sum = 0;
  size_t count = 0;
  VoxelTerms t;
  for (std::uint32_t v : obj.active) {
    if (flesh >= 0 ? obj.label[v] != flesh : obj.label[v] == 0) continue;
    physics.terms(v, f, 0, physics.n_channels(), t);
    double rss = 0;
    for (const auto& c : t.coil) rss += double(std::norm(c));
    // The steady state at this frame (with spin history too: the noise does not follow the
    // history, and a scan's SD is the same with it on or off).
    const double amp = physics.effects().spinhistory ? physics.steady_amp(v, f) : double(t.amp);
    sum += std::abs(amp) * std::sqrt(rss);
    ++count;
  }
  return count ? sum / double(count) : 0.0;
}

}  // namespace pmc::seqsim::detail
