#pragma once
// FFTW planning for the whole process. FFTW's planner — plan creation and destruction, wisdom, and
// the thread count a new plan gets (fftwf_plan_with_nthreads, a global setting) — is process-wide
// state and not thread-safe. Every pmcsim library plans through this file, under its one lock, so
// that plans made on different threads (a scan's engine beside a reconstruction in `pmcsim
// reproduce`) never race, and a thread count set for one plan never leaks into another. FFTW is
// also told to serialise its own planner (fftwf_make_planner_thread_safe), so that a planner call
// this lock does not see cannot corrupt it either.
//
// Executing a plan needs no lock: FFTW's execute functions are thread-safe, and one plan may run
// on several threads at once on different arrays (Plan::execute(in, out)).
#include <fftw3.h>

#include <complex>
#include <functional>
#include <string>

namespace pmc::core::fftw {

// An fftwf_plan owned by this object (move-only), destroyed under the planner lock.
class Plan {
 public:
  Plan() noexcept = default;
  ~Plan();
  Plan(Plan&& other) noexcept;
  Plan& operator=(Plan&& other) noexcept;
  Plan(const Plan&) = delete;
  Plan& operator=(const Plan&) = delete;

  explicit operator bool() const noexcept { return plan_ != nullptr; }
  fftwf_plan get() const noexcept { return plan_; }
  // On the arrays the plan was made for.
  void execute() const { fftwf_execute(plan_); }
  // On other arrays of the same alignment and in-place-ness as those (fftwf_execute_dft; a complex
  // DFT plan only).
  void execute(std::complex<float>* in, std::complex<float>* out) const {
    fftwf_execute_dft(plan_, reinterpret_cast<fftwf_complex*>(in),
                      reinterpret_cast<fftwf_complex*>(out));
  }
  // FFTW's description of the plan (fftwf_sprint_plan); empty for an empty Plan.
  std::string describe() const;
  void reset() noexcept;  // destroys the plan now

 private:
  friend Plan make_plan(int threads, const std::function<fftwf_plan()>& make);
  explicit Plan(fftwf_plan p) noexcept : plan_(p) {}
  fftwf_plan plan_ = nullptr;
};

// Calls `make` under the planner lock, with the planner's thread count set to `threads` (FFTW's
// own threads for that plan; 1: it runs on the calling thread only) and restored afterwards, and
// owns the plan it returns. `make` calls any fftwf_plan_* function (guru, many, 3d; with any
// flags), possibly more than once (e.g. a wisdom-only attempt, then FFTW_ESTIMATE), and returns
// the plan to keep or null; a plan it makes and does not return must be destroyed inside it. It
// must not call back into this file (the lock is not recursive). An empty Plan means FFTW could
// not plan: the caller reports that in its own terms. The first call initialises FFTW's threads
// (fftwf_init_threads); where that fails, every plan is single-threaded.
Plan make_plan(int threads, const std::function<fftwf_plan()>& make);

// FFTW's wisdom (its record of measured plans) from and to a file, under the planner lock. False
// when FFTW could not read or write the file (an absent file imports nothing).
bool import_wisdom(const std::string& path);
bool export_wisdom(const std::string& path);

}  // namespace pmc::core::fftw
