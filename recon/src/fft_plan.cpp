#include "fft_plan.hpp"

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <thread>
#include <utility>

#include "pmc/error.hpp"

namespace pmc::recon::detail {
namespace {

// The FFTW planner is not thread-safe; every planner call goes through this lock.
std::mutex& planner_mutex() {
  static std::mutex m;
  return m;
}

void init_fftw_locked() {
  static bool done = false;
  if (done) return;
  done = true;
  fftwf_init_threads();
  const unsigned hw = std::max(1u, std::thread::hardware_concurrency());
  fftwf_plan_with_nthreads(int(std::min(2u, hw)));
  fftwf_import_wisdom_from_filename(wisdom_path().c_str());  // absent file: nothing imported
}

std::map<std::array<int, 3>, std::shared_ptr<Ifft3Plan>>& cache() {
  static std::map<std::array<int, 3>, std::shared_ptr<Ifft3Plan>> c;
  return c;
}

}  // namespace

std::string wisdom_path() {
  const char* xdg = std::getenv("XDG_CACHE_HOME");
  const char* home = std::getenv("HOME");
  std::filesystem::path base = (xdg && *xdg) ? std::filesystem::path(xdg)
                               : (home && *home) ? std::filesystem::path(home) / ".cache"
                                                 : std::filesystem::temp_directory_path();
  return (base / "pmcsim" / "fftw3f-wisdom").string();
}

Ifft3Plan::Ifft3Plan(const std::array<int, 3>& dims, bool measure) {
  size_ = std::size_t(dims[0]) * std::size_t(dims[1]) * std::size_t(dims[2]);
  buf_ = static_cast<std::complex<float>*>(fftwf_malloc(size_ * sizeof(std::complex<float>)));
  if (!buf_) throw runtime_failure("fft: cannot allocate a " + std::to_string(size_) + "-sample grid");
  auto* b = reinterpret_cast<fftwf_complex*>(buf_);
  // Without `measure`, a measured plan is taken only from wisdom (no measuring), else estimated.
  const unsigned first = measure ? FFTW_MEASURE : (FFTW_MEASURE | FFTW_WISDOM_ONLY);
  plan_ = fftwf_plan_dft_3d(dims[0], dims[1], dims[2], b, b, FFTW_BACKWARD, first);
  measured_ = plan_ != nullptr;
  if (!plan_) plan_ = fftwf_plan_dft_3d(dims[0], dims[1], dims[2], b, b, FFTW_BACKWARD, FFTW_ESTIMATE);
  if (!plan_) {
    fftwf_free(buf_);
    throw runtime_failure("fft: FFTW could not plan a " + std::to_string(dims[2]) + "x" +
                          std::to_string(dims[1]) + "x" + std::to_string(dims[0]) + " transform");
  }
}

Ifft3Plan::~Ifft3Plan() {
  std::lock_guard<std::mutex> lock(planner_mutex());
  fftwf_destroy_plan(plan_);
  fftwf_free(buf_);
}

std::shared_ptr<Ifft3Plan> cached_ifft3(const std::array<int, 3>& dims) {
  std::lock_guard<std::mutex> lock(planner_mutex());
  init_fftw_locked();
  auto& slot = cache()[dims];
  if (!slot) slot = std::make_shared<Ifft3Plan>(dims, false);
  return slot;
}

std::shared_ptr<Ifft3Plan> measure_ifft3(const std::array<int, 3>& dims) {
  std::shared_ptr<Ifft3Plan> old;  // destroyed after the lock is released (its destructor locks)
  std::shared_ptr<Ifft3Plan> plan;
  {
    std::lock_guard<std::mutex> lock(planner_mutex());
    init_fftw_locked();
    plan = std::make_shared<Ifft3Plan>(dims, true);
    old = std::exchange(cache()[dims], plan);
    std::error_code ec;
    std::filesystem::create_directories(std::filesystem::path(wisdom_path()).parent_path(), ec);
    fftwf_export_wisdom_to_filename(wisdom_path().c_str());  // best effort: a cache, not an output
  }
  return plan;
}

}  // namespace pmc::recon::detail
