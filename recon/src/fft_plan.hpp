#pragma once
// In-place 3D inverse FFT plans (FFTW float, multithreaded) kept for the life of the process,
// so that a planning cost is paid once per grid size, not per reconstruction. Planned through
// pmc/core/fftw.hpp (the process's one planner lock).
#include <fftw3.h>

#include <array>
#include <complex>
#include <memory>
#include <mutex>
#include <string>

#include "pmc/core/fftw.hpp"

namespace pmc::recon::detail {

// The result is needed only in the central `keep` of the nx columns (readout oversampling is
// cropped), so the (z, y) pass runs on those columns alone: a third less work than a full 3D
// transform at 2x oversampling. Columns outside the kept band hold x-transformed data only.
class Ifft3Plan {
 public:
  // dims = {nz, ny, nx, keep} in FFTW's row-major order (x fastest in memory).
  Ifft3Plan(const std::array<int, 4>& dims, bool measure);
  Ifft3Plan(const Ifft3Plan&) = delete;
  Ifft3Plan& operator=(const Ifft3Plan&) = delete;

  std::complex<float>* buffer() { return buf_.get(); }
  std::size_t size() const { return size_; }
  void execute() {  // in place on buffer()
    plan_x_.execute();
    plan_zy_.execute();
  }
  std::mutex& mutex() { return mutex_; }
  bool measured() const { return measured_; }

 private:
  struct FftwFree {
    void operator()(std::complex<float>* p) const { fftwf_free(p); }
  };
  std::unique_ptr<std::complex<float>, FftwFree> buf_;  // declared first: freed after the plans
  std::size_t size_ = 0;
  core::fftw::Plan plan_x_, plan_zy_;
  bool measured_ = false;
  std::mutex mutex_;
};

// The cached plan for dims: FFTW_MEASURE when wisdom for it was saved before, else FFTW_ESTIMATE.
std::shared_ptr<Ifft3Plan> cached_ifft3(const std::array<int, 4>& dims);
// Plans dims with FFTW_MEASURE (seconds), stores it in the cache and saves the wisdom file.
std::shared_ptr<Ifft3Plan> measure_ifft3(const std::array<int, 4>& dims);
// ~/.cache/pmcsim/fftw3f-wisdom (or $XDG_CACHE_HOME/pmcsim/...).
std::string wisdom_path();

}  // namespace pmc::recon::detail
