#pragma once
// Shared helpers for the seqsim tests: error norms, reconstruction through pmc::recon, a scratch
// dir.
#include <unistd.h>
#include <cmath>
#include <complex>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "pmc/recon/reconstruct.hpp"
#include "pmc/seqsim/engine.hpp"

namespace seqsim_test {

struct Err {
  double norm = 0, max = 0;  // ‖a−b‖/‖b‖ and max|a−b|/max|b|
};

template <typename A, typename B>
Err rel_error(const std::vector<A>& a, const std::vector<B>& b) {
  double num = 0, den = 0, mx = 0, mref = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    const std::complex<double> x(a[i]), y(b[i]);
    num += std::norm(x - y);
    den += std::norm(y);
    mx = std::max(mx, std::abs(x - y));
    mref = std::max(mref, std::abs(y));
  }
  return {std::sqrt(num / den), mx / mref};
}

inline pmc::recon::KSpace to_recon(const pmc::seqsim::ScanPlan& plan,
                                   const pmc::seqsim::KSpace& ks) {
  const auto& p = plan.protocol;
  pmc::recon::KSpace r;
  r.nro = p.n_readout();
  r.nx = p.matrix[0];
  r.ny = p.matrix[1];
  r.nz = p.matrix[2];
  r.ncoils = ks.n_coils;
  r.fov_mm = p.fov_mm();
  r.tr_ms = p.tr_ms;
  r.te_ms = p.te_ms;
  r.flip_angle_deg = p.flip_deg;
  r.dwell_us = p.dwell_s() * 1e6;
  for (const auto& l : plan.lines) {
    pmc::recon::KSpaceLine kl;
    kl.step1 = l.phase;
    kl.step2 = l.partition;
    kl.scan_counter = std::uint32_t(l.tr);
    kl.echo_time_s = l.t_echo_s;
    r.lines.push_back(kl);
  }
  r.data.assign(ks.data.begin(), ks.data.end());
  return r;
}

inline std::vector<float> sos_image(const pmc::seqsim::ScanPlan& plan,
                                    const pmc::seqsim::KSpace& ks) {
  return pmc::recon::reconstruct_sos(to_recon(plan, ks)).data;
}

inline double nrmse(const std::vector<float>& a, const std::vector<float>& ref) {
  return rel_error(a, ref).norm;
}

inline std::string scratch(const std::string& name) {
  const auto dir = std::filesystem::path(PMC_BINARY_DIR) / "test_seqsim_scratch";
  std::filesystem::create_directories(dir);
  return (dir / name).string();
}

inline int run_pmcsim(const std::string& args, std::string* stderr_text = nullptr) {
  // One file per process: ctest runs the tests of this binary in parallel processes.
  const std::string err = scratch("stderr-" + std::to_string(::getpid()) + ".txt");
  const int rc =
      std::system((std::string(PMCSIM_EXE) + " " + args + " >/dev/null 2>" + err).c_str());
  if (stderr_text) {
    FILE* f = std::fopen(err.c_str(), "r");
    stderr_text->clear();
    if (f) {
      char buf[4096];
      size_t n;
      while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) stderr_text->append(buf, n);
      std::fclose(f);
    }
  }
  return WEXITSTATUS(rc);
}

}  // namespace seqsim_test
