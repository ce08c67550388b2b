#include "prefetch_answers.h"

namespace pmon::monitor {

Prefetched* PrefetchSlot(const void* owner, bool make) {
  thread_local std::vector<Prefetched> slots;
  Prefetched* free = nullptr;
  for (Prefetched& s : slots) {
    if (s.owner == owner) return &s;
    if (s.count == 0 && !free) free = &s;
  }
  if (!make) return nullptr;
  if (!free) {
    if (slots.size() >= 64) slots.clear();  // proxies long gone; only costs round trips
    free = &slots.emplace_back();
  }
  free->owner = owner;
  free->count = 0;
  return free;
}

}  // namespace pmon::monitor
