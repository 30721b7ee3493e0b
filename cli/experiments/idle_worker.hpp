#pragma once
// A worker thread for reproduce's post-processing (registrations, comparisons, panels, plots) that
// runs at the scheduler's idle class (SCHED_IDLE): it gets a core only when the engine's two
// threads leave one idle (a static split waiting for its slower half, the serial parts of a node),
// so it overlaps the next scans without slowing them. Tasks start in the order they are posted.
// wait() runs the tasks still queued in the calling thread (so a worker starved by other processes
// cannot stall the caller), lifts the worker to the normal class for its running task where the
// system allows it, returns when all are done and rethrows the first exception one of them threw
// (later tasks still run, so that what they write is complete). Tasks may thus run two at a time.
// Results must not depend on scheduling: every task is given all it reads and writes only its own
// outputs. Tasks may make FFTW plans (a recon, say): every plan in the process is made under one
// planner lock (pmc/core/fftw.hpp), whatever thread makes it.
#include <condition_variable>
#include <deque>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>

namespace pmc::experiments {

class IdleWorker {
 public:
  IdleWorker();
  ~IdleWorker();  // waits for the posted tasks; never throws (an exception not collected by wait()
                  // is dropped)
  IdleWorker(const IdleWorker&) = delete;
  IdleWorker& operator=(const IdleWorker&) = delete;

  void post(std::function<void()> task);
  void wait();
  // Whether the worker thread got the idle class (false where the system refuses it: it then runs
  // at the lowest nice value instead).
  bool idle_class() const;

 private:
  void loop();
  void run_one(std::function<void()>& task);  // runs it, keeping its exception if it is the first
  mutable std::mutex m_;
  std::condition_variable cv_, done_cv_;
  std::deque<std::function<void()>> queue_;
  bool stop_ = false, busy_ = false, idle_class_ = false, started_ = false;
  std::exception_ptr error_;
  std::thread thread_;
};

}  // namespace pmc::experiments
