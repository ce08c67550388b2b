#include "pmon/framework/signal.h"

#include <algorithm>
#include <cassert>
#include <cstdint>
#include <limits>

namespace pmon {

const char* PushResultName(PushResult r) {
  switch (r) {
    case PushResult::kOk: return "ok";
    case PushResult::kGap: return "gap";
    case PushResult::kDuplicate: return "duplicate";
    case PushResult::kOutOfOrder: return "out_of_order";
  }
  return "unknown";
}

SampleRing::SampleRing(std::size_t capacity, std::int64_t nominal_period_ns, double gap_tolerance)
    : buffer_(capacity), period_ns_(nominal_period_ns), gap_tolerance_(gap_tolerance) {
  assert(capacity > 0 && nominal_period_ns > 0 && gap_tolerance >= 1.0);
}

PushResult SampleRing::Push(const Sample& s) {
  PushResult result = PushResult::kOk;
  if (size_ > 0) {
    const std::int64_t prev = back().stamp_ns;
    if (s.stamp_ns == prev) {
      ++duplicates_;
      return PushResult::kDuplicate;
    }
    if (s.stamp_ns < prev) {
      ++out_of_order_;
      return PushResult::kOutOfOrder;
    }
    // Unsigned: stamps anywhere in int64 are at most 2^64 - 1 apart, and nothing below overflows.
    const std::uint64_t dt = static_cast<std::uint64_t>(s.stamp_ns) - static_cast<std::uint64_t>(prev);
    const std::uint64_t period = static_cast<std::uint64_t>(period_ns_);
    if (static_cast<double>(dt) > gap_tolerance_ * static_cast<double>(period)) {
      // Round to the nearest whole number of periods: jitter does not make a sample go missing.
      const std::uint64_t periods = dt / period + (dt % period >= (period + 1) / 2 ? 1 : 0);
      constexpr std::uint64_t kMax = std::numeric_limits<std::int64_t>::max();
      last_gap_ = periods > 1 ? static_cast<std::int64_t>(std::min(periods - 1, kMax)) : 1;
      missing_ = last_gap_ > std::numeric_limits<std::int64_t>::max() - missing_
                     ? std::numeric_limits<std::int64_t>::max()  // saturates, never wraps
                     : missing_ + last_gap_;
      ++gaps_;
      result = PushResult::kGap;
    }
  }
  const std::size_t cap = buffer_.size();
  if (size_ < cap) {
    buffer_[(head_ + size_) % cap] = s;
    ++size_;
  } else {
    buffer_[head_] = s;
    head_ = (head_ + 1) % cap;
  }
  ++pushed_;
  return result;
}

bool SampleRing::CopyLatest(std::span<Sample> out) const {
  if (out.size() > size_) return false;
  const std::size_t first = size_ - out.size();
  for (std::size_t i = 0; i < out.size(); ++i) out[i] = at(first + i);
  return true;
}

void SampleRing::Clear() {
  head_ = size_ = 0;
  pushed_ = gaps_ = missing_ = duplicates_ = out_of_order_ = last_gap_ = 0;
}

}  // namespace pmon
