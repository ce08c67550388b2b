#pragma once
// Fair scheduling of large batches (issue 17: four clients sending maximum-size batches held
// another client's verdicts back by seconds, because each batch ran whole on the gRPC thread that
// delivered it — the thread that also reads, parses and writes every other stream).
//
// A Monitor stream runs a batch of at most MonitorLimits::slice_samples samples itself, on the
// gRPC thread that delivered it (a 500 Hz stream sends 25). A larger batch is handed here as a
// SliceTask: `workers` threads take the queued tasks in turn, first come first served, run one
// slice of each (RunSlice: about slice_samples samples) and put it back at the tail while it has
// more. So the large batches of N streams share the workers evenly (round-robin per stream), a
// worker is held by one stream for one slice at a time (a stream's first turn checks and converts
// its whole batch: linear, but far cheaper per sample than the pipeline), and gRPC's threads never
// run a large batch's pipeline: a small batch of another stream waits for no large batch at all,
// only for CPU — and the workers can run at a lower priority (`nice`) so that it gets that first.
//
// Threading: Submit may be called from any thread. A task is queued at most once at a time (its
// owner's duty: a stream submits itself only when it is neither queued nor running). RunSlice
// runs on a worker thread, one call at a time per task, after (happens-before) the Submit or the
// RunSlice that queued it. It returns true to be queued again at the tail, false when it is done
// with the scheduler (its batch is finished, or it waits for something and will Submit itself
// again); after false the scheduler does not touch the task again.
// Ownership: tasks are not owned; a task stays alive while it is queued or running.
// Allocation: the queue holds `capacity` tasks and is sized at construction; Submit and the
// workers do not allocate. More than `capacity` tasks queued at once is a bug (asserted).
//
//   SliceScheduler scheduler(/*workers=*/1, /*capacity=*/1024, /*nice=*/10);
//   scheduler.Submit(&task);  // task.RunSlice() runs on a worker until it returns false

#include <condition_variable>
#include <cstddef>
#include <mutex>
#include <thread>
#include <vector>

namespace pmon::monitor {

class SliceTask {
 public:
  virtual ~SliceTask() = default;
  // One slice of work; true: more to do, queue me again.
  virtual bool RunSlice() = 0;
};

class SliceScheduler {
 public:
  // `nice` is added to the workers' nice value (Linux: per thread), so that on a saturated CPU
  // gRPC's threads — every stream's reads, small batches and writes — run before the slices.
  SliceScheduler(int workers, int capacity, int nice = 0);
  // Stops the workers (each finishes its current slice); tasks still queued are not run.
  ~SliceScheduler();
  SliceScheduler(const SliceScheduler&) = delete;
  SliceScheduler& operator=(const SliceScheduler&) = delete;

  void Submit(SliceTask* task);

  int workers() const { return static_cast<int>(threads_.size()); }

 private:
  void Work();

  std::mutex mu_;
  std::condition_variable ready_;
  std::vector<SliceTask*> ring_;  // a FIFO of size_ tasks from head_
  std::size_t head_ = 0, size_ = 0;
  bool stop_ = false;
  const int nice_;
  std::vector<std::thread> threads_;  // last: they read the members above
};

}  // namespace pmon::monitor
