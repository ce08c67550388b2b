#include "pmon/scorbot/cell_clock.h"

#include <algorithm>

#include "absl/strings/str_cat.h"

namespace pmon::scorbot {

namespace {
// How long the ticker sleeps while the back end has nothing left (a replay's end).
constexpr std::chrono::milliseconds kIdlePoll{10};
}  // namespace

CellClock::CellClock(Driver* driver, ClockMode mode, std::size_t ring_capacity)
    : driver_(driver), mode_(mode), ring_(std::max<std::size_t>(ring_capacity, 1)) {
  if (mode_ == ClockMode::kRealTime) ticker_ = std::thread([this] { Tick(); });
}

CellClock::~CellClock() {
  {
    std::lock_guard lock(mu_);
    stop_ = true;
  }
  released_.notify_all();
  published_.notify_all();
  if (ticker_.joinable()) ticker_.join();
}

absl::Status CellClock::Acquire(std::uint64_t owner) {
  std::lock_guard lock(mu_);
  if (owner_ != 0) {
    return absl::FailedPreconditionError(
        absl::StrCat("StreamSensors: another stream holds the cell's clock (",
                     mode_ == ClockMode::kOnDemand ? "on-demand clock: one stream at a time"
                                                   : "an as-fast-as-possible stream is running",
                     ")"));
  }
  owner_ = owner;
  return absl::OkStatus();
}

void CellClock::Release(std::uint64_t owner) {
  {
    std::lock_guard lock(mu_);
    if (owner_ == owner) owner_ = 0;
  }
  released_.notify_all();
}

int CellClock::StepOwned(std::uint64_t owner, std::span<StepRecord> out, const HeldTwist* hold,
                         std::uint64_t episode) {
  std::lock_guard lock(mu_);
  if (owner_ != owner) return 0;
  const int n = driver_->Step(out, hold, episode);
  PublishLocked(out.first(n));
  published_.notify_all();
  return n;
}

void CellClock::PublishLocked(std::span<const StepRecord> records) {
  const std::uint64_t episode = driver_->episode();
  for (const StepRecord& r : records) {
    Entry& e = ring_[seq_ % ring_.size()];
    e.record = r;
    e.episode = episode;
    ++seq_;
  }
}

CellClock::Cursor CellClock::Subscribe() const {
  std::lock_guard lock(mu_);
  return {seq_, driver_->episode()};
}

CellClock::ReadResult CellClock::Read(Cursor* c, std::span<StepRecord> out, std::size_t want,
                                      std::chrono::steady_clock::time_point deadline, int* n,
                                      std::uint64_t* dropped) {
  std::unique_lock lock(mu_);
  *n = 0;
  *dropped = 0;
  want = std::min(want, out.size());
  published_.wait_until(lock, deadline, [&] {
    return stop_ || seq_ - c->next >= want || driver_->episode() != c->episode ||
           driver_->exhausted();
  });
  if (seq_ - c->next > ring_.size()) {
    *dropped = seq_ - ring_.size() - c->next;
    c->next = seq_ - ring_.size();
  }
  while (static_cast<std::size_t>(*n) < out.size() && c->next < seq_) {
    const Entry& e = ring_[c->next % ring_.size()];
    if (e.episode != c->episode) return ReadResult::kNewEpisode;
    out[(*n)++] = e.record;
    ++c->next;
  }
  if (static_cast<std::size_t>(*n) >= want && want > 0) return ReadResult::kOk;
  if (driver_->episode() != c->episode) return ReadResult::kNewEpisode;
  if (driver_->exhausted()) return ReadResult::kExhausted;
  return ReadResult::kTimeout;
}

std::uint64_t CellClock::overruns() const {
  std::lock_guard lock(mu_);
  return overruns_;
}

void CellClock::Tick() {
  auto next = std::chrono::steady_clock::now();
  StepRecord rec;
  for (;;) {
    {
      std::unique_lock lock(mu_);
      if (owner_ != 0) {
        released_.wait(lock, [&] { return stop_ || owner_ == 0; });
        next = std::chrono::steady_clock::now();
      }
      if (stop_) return;
      if (driver_->exhausted()) {
        released_.wait_for(lock, kIdlePoll, [&] { return stop_; });
        next = std::chrono::steady_clock::now();
        continue;
      }
      if (driver_->Step({&rec, 1}) == 1) PublishLocked({&rec, 1});
    }
    published_.notify_all();
    next += std::chrono::nanoseconds(driver_->sample_period_ns());
    const auto now = std::chrono::steady_clock::now();
    if (now - next > kMaxLag) {
      next = now;
      std::lock_guard lock(mu_);
      ++overruns_;
    }
    std::this_thread::sleep_until(next);
  }
}

}  // namespace pmon::scorbot
