#include "idle_worker.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

namespace pmc::experiments {

IdleWorker::IdleWorker() : thread_([this] { loop(); }) {
  std::unique_lock<std::mutex> lock(m_);
  done_cv_.wait(lock, [this] { return started_; });
}

IdleWorker::~IdleWorker() {
  {
    std::lock_guard<std::mutex> lock(m_);
    stop_ = true;
  }
  cv_.notify_all();
  thread_.join();
}

bool IdleWorker::idle_class() const {
  std::lock_guard<std::mutex> lock(m_);
  return idle_class_;
}

void IdleWorker::post(std::function<void()> task) {
  {
    std::lock_guard<std::mutex> lock(m_);
    queue_.push_back(std::move(task));
  }
  cv_.notify_all();
}

void IdleWorker::run_one(std::function<void()>& task) {
  std::exception_ptr err;
  try {
    task();
  } catch (...) {
    err = std::current_exception();
  }
  if (err) {
    std::lock_guard<std::mutex> lock(m_);
    if (!error_) error_ = err;
  }
}

void IdleWorker::wait() {
  // The caller has nothing else to do: it runs what is still queued itself, at its own priority, so
  // that other processes keeping every core busy cannot stall it behind an idle-class thread.
  for (;;) {
    std::function<void()> task;
    {
      std::lock_guard<std::mutex> lock(m_);
      if (queue_.empty()) break;
      task = std::move(queue_.front());
      queue_.pop_front();
    }
    run_one(task);
  }
  // The task the worker is running now: lift the worker to the normal class meanwhile where the
  // system allows it (root, or RLIMIT_NICE), and back to idle after.
  sched_param normal{};
  const bool lifted =
      idle_class() && pthread_setschedparam(thread_.native_handle(), SCHED_OTHER, &normal) == 0;
  {
    std::unique_lock<std::mutex> lock(m_);
    done_cv_.wait(lock, [this] { return queue_.empty() && !busy_; });
  }
  if (lifted) {
    sched_param idle{};
    pthread_setschedparam(thread_.native_handle(), SCHED_IDLE, &idle);
  }
  std::lock_guard<std::mutex> lock(m_);
  if (error_) {
    auto e = error_;
    error_ = nullptr;
    std::rethrow_exception(e);
  }
}

void IdleWorker::loop() {
  sched_param p{};
  const bool got_idle = pthread_setschedparam(pthread_self(), SCHED_IDLE, &p) == 0;
  // Linux: nice is per thread; the fallback where SCHED_IDLE is refused.
  if (!got_idle) setpriority(PRIO_PROCESS, pid_t(syscall(SYS_gettid)), 19);
  {
    std::lock_guard<std::mutex> lock(m_);
    idle_class_ = got_idle;
    started_ = true;
  }
  done_cv_.notify_all();
  for (;;) {
    std::function<void()> task;
    {
      std::unique_lock<std::mutex> lock(m_);
      cv_.wait(lock, [this] { return stop_ || !queue_.empty(); });
      if (queue_.empty()) return;  // stop_ and nothing left
      task = std::move(queue_.front());
      queue_.pop_front();
      busy_ = true;
    }
    run_one(task);
    {
      std::lock_guard<std::mutex> lock(m_);
      busy_ = false;
    }
    done_cv_.notify_all();
  }
}

}  // namespace pmc::experiments
