#pragma once
// The host's side of the plugin boundary (monitor_plugin.h): every call is wrapped, anything a
// plugin throws is caught, turned into a status and marks the monitor faulted (a faulted monitor
// answers INTERNAL / kInternal until it is configured again), and the lifecycle written in
// monitor_plugin.h is enforced here, so a call out of order never reaches the plugin:
//
//   call        | allowed in           | otherwise
//   ------------+----------------------+----------------------------------------------
//   Configure   | any state            | —   (ok: configured, or trained when the plugin
//               |                      |      needs no training; error: created)
//   Train       | configured, trained  | FAILED_PRECONDITION "... Train before Configure"
//   LoadModel   | configured, trained  | FAILED_PRECONDITION
//   SaveModel   | trained              | FAILED_PRECONDITION
//   Recognize   | trained              | kNotTrained
//
// A guard wrapped around a plugin that is already trained (the plugin's trained() says so) starts
// in "trained"; otherwise in "created". The state is the guard's own: wrap a plugin once per
// owner (a pipeline, a training run), as the engine does.
//
// Threading: Configure/Train/LoadModel must be serialised by the caller (the host does);
// Recognize may run on several threads once trained. Allocation: none beyond the plugin's.
//
//   GuardedMonitor g(loaded.plugin);
//   PMON_RETURN_IF_ERROR(g.Configure("{}", task));
//   PMON_ASSIGN_OR_RETURN(TrainReport r, g.Train(set));
//   RecognizeCode c = g.Recognize(window, admissible, out);

#include <memory>
#include <span>
#include <string>
#include <string_view>

#include "absl/status/statusor.h"
#include "pmon/framework/monitor_plugin.h"
#include "pmon/framework/window_prefetch.h"

namespace pmon {

enum class Lifecycle { kCreated, kConfigured, kTrained };
const char* LifecycleName(Lifecycle s);

class GuardedMonitor {
 public:
  explicit GuardedMonitor(std::shared_ptr<MonitorPlugin> plugin);

  const PluginInfo& info() const { return info_; }
  bool faulted() const { return faulted_; }
  const std::string& fault() const { return fault_; }
  bool trained() const;
  Lifecycle state() const { return state_; }

  absl::Status Configure(std::string_view json, const TaskModel& task);
  absl::StatusOr<TrainReport> Train(const TrainingSet& set);
  RecognizeCode Recognize(const EventWindow& window, std::span<const int> admissible,
                          Recognition& out) const;
  // The plugin's WindowPrefetch (window_prefetch.h), when it has one and is trained and not
  // faulted; otherwise nothing (its Recognize calls then answer as always).
  void Prefetch(const EventWindow& window, std::span<const std::span<const int>> sets) const;
  void DropPrefetch() const;
  absl::StatusOr<std::string> SaveModel() const;
  absl::Status LoadModel(std::string_view bytes);

  MonitorPlugin& plugin() { return *plugin_; }

 private:
  void Fault(std::string what) const;
  absl::Status OutOfOrder(std::string_view call, std::string_view needs) const;
  std::shared_ptr<MonitorPlugin> plugin_;
  const WindowPrefetch* prefetch_ = nullptr;  // plugin_'s, if it is one
  PluginInfo info_;
  Lifecycle state_ = Lifecycle::kCreated;
  mutable bool faulted_ = false;
  mutable std::string fault_;
};

}  // namespace pmon
