#include "fft_plan.hpp"

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <thread>
#include <utility>

#include "pmc/core/error.hpp"

namespace pmc::recon::detail {
namespace {

// FFTW's threads for recon's plans: the reconstruction runs one transform at a time.
int plan_threads() {
  const unsigned hw = std::max(1u, std::thread::hardware_concurrency());
  return int(std::min(2u, hw));
}

// The plan cache; its lock is taken before the planner's (core/fftw.hpp), never inside it.
std::mutex& cache_mutex() {
  static std::mutex m;
  return m;
}

std::map<std::array<int, 4>, std::shared_ptr<Ifft3Plan>>& cache() {
  static std::map<std::array<int, 4>, std::shared_ptr<Ifft3Plan>> c;
  return c;
}

// With cache_mutex held: the saved wisdom, imported before recon's first plan.
void import_wisdom_once_locked() {
  static bool done = false;
  if (done) return;
  done = true;
  core::fftw::import_wisdom(wisdom_path());  // absent file: nothing imported
}

}  // namespace

std::string wisdom_path() {
  const char* xdg = std::getenv("XDG_CACHE_HOME");
  const char* home = std::getenv("HOME");
  std::filesystem::path base = (xdg && *xdg)     ? std::filesystem::path(xdg)
                               : (home && *home) ? std::filesystem::path(home) / ".cache"
                                                 : std::filesystem::temp_directory_path();
  return (base / "pmcsim" / "fftw3f-wisdom").string();
}

namespace {
// Without `measure`, a measured plan is taken only from wisdom (never measuring), else estimated.
template <typename Make>
core::fftw::Plan plan_with_fallback(bool measure, bool& measured, Make make) {
  bool from_flags = false;
  core::fftw::Plan plan = core::fftw::make_plan(plan_threads(), [&] {
    fftwf_plan p = make(measure ? FFTW_MEASURE : (FFTW_MEASURE | FFTW_WISDOM_ONLY));
    from_flags = p != nullptr;
    return p ? p : make(FFTW_ESTIMATE);
  });
  measured = measured && from_flags;
  return plan;
}
}  // namespace

Ifft3Plan::Ifft3Plan(const std::array<int, 4>& dims, bool measure) {
  const int nz = dims[0], ny = dims[1], nx = dims[2], keep = dims[3];
  size_ = std::size_t(nz) * std::size_t(ny) * std::size_t(nx);
  buf_.reset(static_cast<std::complex<float>*>(fftwf_malloc(size_ * sizeof(std::complex<float>))));
  if (!buf_)
    throw runtime_failure("fft: cannot allocate a " + std::to_string(size_) + "-sample grid");
  auto* b = reinterpret_cast<fftwf_complex*>(buf_.get());
  auto* centre = b + (nx / 2 - keep / 2);
  measured_ = true;
  // Pass 1: every row along x. Pass 2: (z, y) transforms of the kept columns only.
  plan_x_ = plan_with_fallback(measure, measured_, [&](unsigned flags) {
    return fftwf_plan_many_dft(1, &nx, ny * nz, b, nullptr, 1, nx, b, nullptr, 1, nx, FFTW_BACKWARD,
                               flags);
  });
  const int n_zy[2] = {nz, ny};
  plan_zy_ = plan_with_fallback(measure, measured_, [&](unsigned flags) {
    return fftwf_plan_many_dft(2, n_zy, keep, centre, n_zy, nx, 1, centre, n_zy, nx, 1,
                               FFTW_BACKWARD, flags);
  });
  if (!plan_x_ || !plan_zy_)
    throw runtime_failure("fft: FFTW could not plan a " + std::to_string(nx) + "x" +
                          std::to_string(ny) + "x" + std::to_string(nz) + " transform");
}

std::shared_ptr<Ifft3Plan> cached_ifft3(const std::array<int, 4>& dims) {
  std::lock_guard<std::mutex> lock(cache_mutex());
  import_wisdom_once_locked();
  auto& slot = cache()[dims];
  if (!slot) slot = std::make_shared<Ifft3Plan>(dims, false);
  return slot;
}

std::shared_ptr<Ifft3Plan> measure_ifft3(const std::array<int, 4>& dims) {
  std::shared_ptr<Ifft3Plan> old;  // destroyed after the cache lock is released
  std::shared_ptr<Ifft3Plan> plan;
  {
    std::lock_guard<std::mutex> lock(cache_mutex());
    import_wisdom_once_locked();
    plan = std::make_shared<Ifft3Plan>(dims, true);
    old = std::exchange(cache()[dims], plan);
    std::error_code ec;
    std::filesystem::create_directories(std::filesystem::path(wisdom_path()).parent_path(), ec);
    core::fftw::export_wisdom(wisdom_path());  // best effort: a cache, not an output
  }
  return plan;
}

}  // namespace pmc::recon::detail
