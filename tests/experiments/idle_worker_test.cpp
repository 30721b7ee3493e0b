// The idle worker that overlaps reproduce's post-processing with the next scans.
#include "experiments/idle_worker.hpp"

#include <gtest/gtest.h>
#include <pthread.h>
#include <sched.h>

#include <atomic>
#include <chrono>
#include <future>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

namespace pmc::experiments {

TEST(IdleWorker, RunsTasksInPostedOrderOnOneOtherThreadAtTheIdleClass) {
  IdleWorker w;
  std::vector<int> order;  // written by the worker only, read after wait()
  std::vector<std::thread::id> ids;
  int policy = -1;
  std::atomic<int> done{0};
  for (int i = 0; i < 20; ++i)
    w.post([&, i] {
      order.push_back(i);
      ids.push_back(std::this_thread::get_id());
      sched_param p{};
      pthread_getschedparam(pthread_self(), &policy, &p);
      ++done;
    });
  // Not wait() at once: it would run what is still queued in this thread.
  while (done.load() < 20) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  w.wait();
  ASSERT_EQ(order.size(), 20u);
  for (int i = 0; i < 20; ++i) EXPECT_EQ(order[i], i);
  for (const auto& id : ids) {
    EXPECT_EQ(id, ids.front());
    EXPECT_NE(id, std::this_thread::get_id());
  }
  // Linux lets any thread lower itself to SCHED_IDLE; the fallback (nice 19) is reported.
  if (w.idle_class()) {
    EXPECT_EQ(policy, SCHED_IDLE);
  } else {
    EXPECT_EQ(policy, SCHED_OTHER);
  }
  // The caller's own thread is left as it was.
  int mine = -1;
  sched_param mp{};
  pthread_getschedparam(pthread_self(), &mine, &mp);
  EXPECT_NE(mine, SCHED_IDLE);
}

// The message wait() rethrows, or "" when it returns normally.
std::string wait_failure(IdleWorker& w) {
  try {
    w.wait();
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

TEST(IdleWorker, WaitRethrowsAFailureAndStillRunsTheLaterTasks) {
  IdleWorker w;
  std::atomic<int> ran{0};
  w.post([&] { ++ran; });
  w.post([] { throw std::runtime_error("first"); });
  w.post([&] { ++ran; });
  w.post([&] { ++ran; });
  EXPECT_EQ(wait_failure(w), "first");
  EXPECT_EQ(ran.load(), 3);
  EXPECT_EQ(wait_failure(w), "");  // the failure was collected: the worker is usable again
  w.post([] { throw std::runtime_error("second"); });
  w.post([&] { ++ran; });
  EXPECT_EQ(wait_failure(w), "second");
  EXPECT_EQ(ran.load(), 4);
}

TEST(IdleWorker, DestructorFinishesEveryPostedTask) {
  std::atomic<int> ran{0};
  {
    IdleWorker w;
    for (int i = 0; i < 5; ++i)
      w.post([&] {
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
        ++ran;
      });
  }
  EXPECT_EQ(ran.load(), 5);
}

TEST(IdleWorker, WaitRunsWhatIsQueuedInTheCallerSoAStarvedWorkerCannotStallIt) {
  IdleWorker w;
  // The first task blocks the worker until the second has run: only the caller, in wait(), can run
  // the second (or the worker, if the caller took the first). Either way wait() returns.
  std::promise<void> second_ran;
  auto gate = second_ran.get_future().share();
  std::atomic<bool> first_saw_second{false};
  std::atomic<int> ran{0};
  std::thread::id second_thread;
  w.post([&] {
    first_saw_second = gate.wait_for(std::chrono::seconds(120)) == std::future_status::ready;
    ++ran;
  });
  w.post([&] {
    second_thread = std::this_thread::get_id();
    second_ran.set_value();
    ++ran;
  });
  w.wait();
  EXPECT_EQ(ran.load(), 2);
  EXPECT_TRUE(first_saw_second.load());
}

}  // namespace pmc::experiments
