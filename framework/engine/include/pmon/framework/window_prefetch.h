#pragma once
// An optional second interface of a MonitorPlugin implementation on the host's side (the plugin
// SDK does not have it: plugins never see it): one window scored against several admissible sets
// in one go, the answers kept for the Recognize calls that follow on the same thread. The plugin
// proxy implements it (services/monitor/src/plugin_proxy.h), so that a window the belief also
// scores in its other candidate states (Pipeline, StateTracker::ExtraStates) costs one round trip
// to the plugin host instead of one per state (docs/isolation.md "Latency under load"). In
// process there is nothing to save and nothing implements it.
//
// Contract. Prefetch(window, sets) may compute the answers of Recognize(window, sets[i]) ahead.
// A later Recognize on the same thread, for the same window (the same sample and feature buffers,
// onset and stamps) and an admissible set equal to one of `sets`, answers from them — once each,
// exactly what it would have answered itself. DropPrefetch forgets this thread's answers (the
// pipeline calls it as soon as the window is done, so a buffer reused by the next window is
// never answered from the last). Neither throws. A Prefetch that fails (the host is down, hung,
// or the plugin threw) keeps nothing, and the Recognize calls then run as usual and meet the
// failure themselves.
// Threading: the answers are the calling thread's. Allocation: buffers grow to the largest batch
// and are kept.
//
//   if (const auto* p = dynamic_cast<const WindowPrefetch*>(plugin.get())) p->Prefetch(w, sets);
//   ... plugin->Recognize(w, sets[0], out) ...   // answered from the prefetch
//   p->DropPrefetch();

#include <span>

#include "pmon/framework/monitor_plugin.h"

namespace pmon {

class WindowPrefetch {
 public:
  virtual ~WindowPrefetch() = default;
  virtual void Prefetch(const EventWindow& window,
                        std::span<const std::span<const int>> sets) const = 0;
  virtual void DropPrefetch() const = 0;
};

}  // namespace pmon
