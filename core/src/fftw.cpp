#include "pmc/core/fftw.hpp"

#include <cstdlib>
#include <mutex>
#include <utility>

namespace pmc::core::fftw {
namespace {

std::mutex& planner_mutex() {
  static std::mutex m;
  return m;
}

// With the lock held: FFTW's threads set up once; false where they are unavailable.
bool threads_ready_locked() {
  static const bool ready = [] {
    if (fftwf_init_threads() == 0) return false;
    fftwf_make_planner_thread_safe();
    return true;
  }();
  return ready;
}

}  // namespace

Plan::~Plan() { reset(); }

Plan::Plan(Plan&& other) noexcept : plan_(std::exchange(other.plan_, nullptr)) {}

Plan& Plan::operator=(Plan&& other) noexcept {
  if (this != &other) {
    reset();
    plan_ = std::exchange(other.plan_, nullptr);
  }
  return *this;
}

void Plan::reset() noexcept {
  if (!plan_) return;
  const std::lock_guard<std::mutex> lock(planner_mutex());
  fftwf_destroy_plan(std::exchange(plan_, nullptr));
}

std::string Plan::describe() const {
  if (!plan_) return {};
  char* text = nullptr;
  {
    const std::lock_guard<std::mutex> lock(planner_mutex());
    text = fftwf_sprint_plan(plan_);
  }
  std::string out = text ? text : "";
  std::free(text);
  return out;
}

Plan make_plan(int threads, const std::function<fftwf_plan()>& make) {
  const std::lock_guard<std::mutex> lock(planner_mutex());
  if (!threads_ready_locked()) return Plan(make());
  const int before = fftwf_planner_nthreads();
  fftwf_plan_with_nthreads(threads > 1 ? threads : 1);
  fftwf_plan p = nullptr;
  try {
    p = make();
  } catch (...) {
    fftwf_plan_with_nthreads(before);
    throw;
  }
  fftwf_plan_with_nthreads(before);
  return Plan(p);
}

bool import_wisdom(const std::string& path) {
  const std::lock_guard<std::mutex> lock(planner_mutex());
  return fftwf_import_wisdom_from_filename(path.c_str()) != 0;
}

bool export_wisdom(const std::string& path) {
  const std::lock_guard<std::mutex> lock(planner_mutex());
  return fftwf_export_wisdom_to_filename(path.c_str()) != 0;
}

}  // namespace pmc::core::fftw
