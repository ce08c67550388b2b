#include "pmon/framework/guarded_monitor.h"

namespace pmon {

const char* LifecycleName(Lifecycle s) {
  switch (s) {
    case Lifecycle::kCreated:
      return "created";
    case Lifecycle::kConfigured:
      return "configured";
    case Lifecycle::kTrained:
      return "trained";
  }
  return "?";
}

GuardedMonitor::GuardedMonitor(std::shared_ptr<MonitorPlugin> plugin)
    : plugin_(std::move(plugin)), prefetch_(dynamic_cast<const WindowPrefetch*>(plugin_.get())) {
  try {
    info_ = plugin_->Info();
  } catch (...) {
    Fault("Info() threw");
  }
  if (trained()) state_ = Lifecycle::kTrained;
}

void GuardedMonitor::Fault(std::string what) const {
  faulted_ = true;
  fault_ = std::move(what);
}

absl::Status GuardedMonitor::OutOfOrder(std::string_view call, std::string_view needs) const {
  return absl::FailedPreconditionError("monitor '" + info_.name + "': " + std::string(call) +
                                       " while " + LifecycleName(state_) + " (needs " +
                                       std::string(needs) + ")");
}

bool GuardedMonitor::trained() const {
  if (faulted_) return false;
  try {
    return plugin_->trained();
  } catch (...) {
    Fault("trained() threw");
    return false;
  }
}

#define PMON_GUARD(call, label)                                    \
  try {                                                            \
    return call;                                                   \
  } catch (const std::exception& e) {                              \
    Fault(std::string(label) + " threw: " + e.what());             \
  } catch (...) {                                                  \
    Fault(std::string(label) + " threw a non-standard exception"); \
  }                                                                \
  return absl::InternalError("monitor '" + info_.name + "' faulted: " + fault_)

absl::Status GuardedMonitor::Configure(std::string_view json, const TaskModel& task) {
  faulted_ = false;
  fault_.clear();
  state_ = Lifecycle::kCreated;
  absl::Status s = [&]() -> absl::Status {
    PMON_GUARD(plugin_->Configure(json, task), "Configure");
  }();
  if (s.ok()) state_ = info_.needs_training ? Lifecycle::kConfigured : Lifecycle::kTrained;
  return s;
}

absl::StatusOr<TrainReport> GuardedMonitor::Train(const TrainingSet& set) {
  if (faulted_) return absl::InternalError("monitor '" + info_.name + "' faulted: " + fault_);
  if (state_ == Lifecycle::kCreated) return OutOfOrder("Train before Configure", "configured");
  absl::StatusOr<TrainReport> r = [&]() -> absl::StatusOr<TrainReport> {
    PMON_GUARD(plugin_->Train(set), "Train");
  }();
  if (r.ok()) state_ = Lifecycle::kTrained;
  return r;
}

absl::StatusOr<std::string> GuardedMonitor::SaveModel() const {
  if (faulted_) return absl::InternalError("monitor '" + info_.name + "' faulted: " + fault_);
  if (state_ != Lifecycle::kTrained) return OutOfOrder("SaveModel", "trained");
  PMON_GUARD(plugin_->SaveModel(), "SaveModel");
}

absl::Status GuardedMonitor::LoadModel(std::string_view bytes) {
  if (faulted_) return absl::InternalError("monitor '" + info_.name + "' faulted: " + fault_);
  if (state_ == Lifecycle::kCreated) return OutOfOrder("LoadModel before Configure", "configured");
  absl::Status s = [&]() -> absl::Status { PMON_GUARD(plugin_->LoadModel(bytes), "LoadModel"); }();
  if (s.ok()) state_ = Lifecycle::kTrained;
  return s;
}

#undef PMON_GUARD

RecognizeCode GuardedMonitor::Recognize(const EventWindow& window, std::span<const int> admissible,
                                        Recognition& out) const {
  if (faulted_) return RecognizeCode::kInternal;
  if (state_ != Lifecycle::kTrained) return RecognizeCode::kNotTrained;
  try {
    const RecognizeCode c = plugin_->Recognize(window, admissible, out);
    if (c == RecognizeCode::kInternal) Fault("Recognize returned internal");
    return c;
  } catch (const std::exception& e) {
    Fault(std::string("Recognize threw: ") + e.what());
  } catch (...) {
    Fault("Recognize threw a non-standard exception");
  }
  return RecognizeCode::kInternal;
}

}  // namespace pmon

namespace pmon {

void GuardedMonitor::Prefetch(const EventWindow& window,
                              std::span<const std::span<const int>> sets) const {
  if (!prefetch_ || faulted_ || state_ != Lifecycle::kTrained) return;
  try {
    prefetch_->Prefetch(window, sets);
  } catch (...) {  // never thrown by the contract; a failed prefetch only costs round trips
  }
}

void GuardedMonitor::DropPrefetch() const {
  if (prefetch_) prefetch_->DropPrefetch();
}

}  // namespace pmon
