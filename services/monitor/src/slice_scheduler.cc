#include "slice_scheduler.h"

#include <pthread.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <cassert>

namespace pmon::monitor {

SliceScheduler::SliceScheduler(int workers, int capacity, int nice)
    : ring_(static_cast<std::size_t>(capacity > 0 ? capacity : 1)), nice_(nice) {
  for (int i = 0; i < workers; ++i) {
    threads_.emplace_back([this] { Work(); });
    pthread_setname_np(threads_.back().native_handle(), "pmon-slice");
  }
}

SliceScheduler::~SliceScheduler() {
  {
    std::lock_guard<std::mutex> l(mu_);
    stop_ = true;
  }
  ready_.notify_all();
  for (std::thread& t : threads_) t.join();
}

void SliceScheduler::Submit(SliceTask* task) {
  {
    std::lock_guard<std::mutex> l(mu_);
    assert(size_ < ring_.size() && "more tasks queued than the scheduler's capacity");
    ring_[(head_ + size_) % ring_.size()] = task;
    ++size_;
  }
  ready_.notify_one();
}

void SliceScheduler::Work() {
  // Linux: a thread's nice value is its own. Raising it needs no privilege; failing to is
  // harmless (the slices then compete with gRPC's threads as equals).
  if (nice_ != 0) {
    const auto tid = static_cast<id_t>(syscall(SYS_gettid));
    setpriority(PRIO_PROCESS, tid, getpriority(PRIO_PROCESS, tid) + nice_);
  }
  std::unique_lock<std::mutex> l(mu_);
  for (;;) {
    ready_.wait(l, [this] { return stop_ || size_ > 0; });
    if (stop_) return;
    SliceTask* task = ring_[head_];
    head_ = (head_ + 1) % ring_.size();
    --size_;
    l.unlock();
    const bool again = task->RunSlice();
    l.lock();
    if (again) {
      ring_[(head_ + size_) % ring_.size()] = task;
      ++size_;
    }
  }
}

}  // namespace pmon::monitor
