#pragma once
// What PluginProxy::Prefetch keeps for the Recognize calls that follow on the same thread
// (window_prefetch.h, plugin_proxy.h): per thread, one slot per proxy, each holding the answers
// of one kRecognizeMany for one window.
// Threading: a slot is its thread's own (thread_local); nothing is shared. Ownership: the slots
// live as long as the thread; a pointer from PrefetchSlot is valid until the next call on that
// thread. Allocation: a slot's vectors grow to the largest batch and keep it; at most 64 slots
// per thread (past that they are dropped, which only costs round trips).
//
//   Prefetched* slot = PrefetchSlot(this, /*make=*/true);   // in Prefetch: fill it
//   if (Prefetched* s = PrefetchSlot(this, false); s && s->count && s->Same(window)) { ... }

#include <cstddef>
#include <cstdint>
#include <vector>

#include "pmon/framework/monitor_plugin.h"

namespace pmon::monitor {

// The answers one Prefetch left for this thread, per proxy (window_prefetch.h). The window is
// known by its buffers, onset and stamps: an answer is given only for the very window it was
// computed on, and DropPrefetch ends it in any case.
struct Prefetched {
  struct Answer {
    std::vector<int> set;
    std::int32_t code = 0, best = -1;
    double confidence = 0;
    std::int64_t compute_ns = 0, cpu_ns = 0;
    std::vector<double> scores;
    bool used = false;
  };
  const void* owner = nullptr;
  const Sample* samples = nullptr;
  std::size_t size = 0;
  int onset = 0;
  const double* features = nullptr;
  std::int64_t first_ns = 0, last_ns = 0;
  std::size_t count = 0;  // answers[0, count) are this window's
  std::vector<Answer> answers;

  bool Same(const EventWindow& w) const {
    return w.samples.data() == samples && w.samples.size() == size && w.onset_index == onset &&
           w.features.data == features && !w.samples.empty() &&
           w.samples.front().stamp_ns == first_ns && w.samples.back().stamp_ns == last_ns;
  }
};

// This thread's slot for `owner`; made (or a dropped one reused) when `make`, else nullptr when
// it has none.
Prefetched* PrefetchSlot(const void* owner, bool make);

}  // namespace pmon::monitor
