#include "pmon/framework/signal.h"

#include <cassert>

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
    const std::int64_t dt = s.stamp_ns - back().stamp_ns;
    if (dt == 0) {
      ++duplicates_;
      return PushResult::kDuplicate;
    }
    if (dt < 0) {
      ++out_of_order_;
      return PushResult::kOutOfOrder;
    }
    if (static_cast<double>(dt) > gap_tolerance_ * static_cast<double>(period_ns_)) {
      // Round to the nearest whole number of periods: jitter does not make a sample go missing.
      const std::int64_t periods = (dt + period_ns_ / 2) / period_ns_;
      last_gap_ = periods > 1 ? periods - 1 : 1;
      missing_ += last_gap_;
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
