#pragma once
// Who advances the driver's simulation clock, and how fast.
//
//   kRealTime  a ticker thread steps the cell once per sensor period (the back end's: 2 ms, or a replayed log's) against the steady
//              wall clock, whether or not anyone streams; real-time sensor streams subscribe to
//              what it publishes. A stream that asks for "as fast as possible" takes the clock
//              exclusively: the ticker pauses and that stream steps the cell back to back.
//   kOnDemand  nothing steps the cell unless a sensor stream holds the clock: real-time streams
//              then pace it themselves at 500 Hz, fast streams step back to back. One stream at
//              a time. Between streams the cell is frozen, so an episode is deterministic.
//
// Published samples go into a ring of fixed capacity (allocated once); a subscriber that falls
// more than a ring behind loses the oldest samples and is told how many.
//
// Threading: every method may be called from any thread. Lock order: this class's mutex, then
// the Driver's (the Driver never calls back).

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <span>
#include <thread>
#include <vector>

#include "absl/status/status.h"
#include "pmon/scorbot/driver.h"

namespace pmon::scorbot {

enum class ClockMode { kRealTime, kOnDemand };

class CellClock {
 public:
  // A ticker that falls this far behind the wall clock (a stalled machine) resynchronises
  // instead of bursting to catch up; each time is counted in overruns().
  static constexpr std::chrono::milliseconds kMaxLag{100};

  CellClock(Driver* driver, ClockMode mode, std::size_t ring_capacity = 8192);
  ~CellClock();  // stops the ticker
  CellClock(const CellClock&) = delete;
  CellClock& operator=(const CellClock&) = delete;

  ClockMode mode() const { return mode_; }

  // Exclusive ownership for `owner` (> 0). FAILED_PRECONDITION when another stream holds it.
  absl::Status Acquire(std::uint64_t owner);
  void Release(std::uint64_t owner);
  // Steps the cell (the owner only; within `episode`, see Driver::Step) and publishes the records.
  int StepOwned(std::uint64_t owner, std::span<StepRecord> out, const HeldTwist* hold = nullptr,
                std::uint64_t episode = Driver::kAnyEpisode);

  struct Cursor {
    std::uint64_t next = 0;     // sequence number of the next record to read
    std::uint64_t episode = 0;  // the episode the subscriber follows
  };
  Cursor Subscribe() const;
  enum class ReadResult { kOk, kTimeout, kNewEpisode, kExhausted };
  // Waits until `want` records past the cursor exist (or `deadline`), then copies up to
  // out.size() of them. *n gets the number copied, *dropped the number lost before them.
  // kNewEpisode: the next record belongs to a later episode (a ResetScenario happened); records
  // of the subscriber's episode were copied first. kExhausted: the back end has no more samples.
  ReadResult Read(Cursor* cursor, std::span<StepRecord> out, std::size_t want,
                  std::chrono::steady_clock::time_point deadline, int* n, std::uint64_t* dropped);

  std::uint64_t overruns() const;

 private:
  struct Entry {
    StepRecord record;
    std::uint64_t episode = 0;
  };
  void Tick();
  void PublishLocked(std::span<const StepRecord> records);

  Driver* const driver_;
  const ClockMode mode_;
  mutable std::mutex mu_;
  std::condition_variable published_;
  std::condition_variable released_;
  std::vector<Entry> ring_;
  std::uint64_t seq_ = 0;  // records published so far
  std::uint64_t owner_ = 0;
  std::uint64_t overruns_ = 0;
  bool stop_ = false;
  std::thread ticker_;
};

}  // namespace pmon::scorbot
