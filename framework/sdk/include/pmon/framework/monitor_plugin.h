#pragma once
// The monitor plugin contract. A monitor is a shared library (a CMake MODULE built with
// pmon_add_plugin) that exports, through Boost.DLL, one factory and the API version it was built
// against (PMON_EXPORT_MONITOR in plugin_export.h). The host checks the version before it calls
// anything else, and keeps the library loaded as long as any object from it lives
// (plugin_loader.h).
//
// Lifecycle (each call valid only in the states listed). The host enforces the order
// (GuardedMonitor, pmon/framework/guarded_monitor.h in the engine): a call out of order never
// reaches the plugin — Train, LoadModel or SaveModel answer FAILED_PRECONDITION, Recognize
// kNotTrained — so a plugin need not re-check its state.
//
//   state        | call                  | next state
//   -------------+-----------------------+----------------------------------------------
//   created      | Info()                | created
//   created      | Configure(json, task) | configured  (error: stays created)
//   configured   | Train(set)            | trained     (monitors with needs_training=false
//   configured   | LoadModel(bytes)      | trained      are trained once configured)
//   trained      | Recognize(...)        | trained
//   trained      | SaveModel()           | trained
//   trained      | Configure / Train /   | as above (a new configuration drops the model)
//                | LoadModel             |
//
// A plugin's configuration is JSON text (on the wire a google.protobuf.Struct) that it parses into
// its own options message with ParseOptions (options.h); plugin_helpers.h has the rest of the
// boilerplate (the end of Recognize, the model envelope).
//
// Only plain structs, spans, absl::Status and protobuf messages cross this interface; Eigen, FFTW
// and Boost types stay inside the plugins.
//
// Errors are values. No exception may cross the boundary: a plugin catches its own. The host
// still wraps every call (GuardedMonitor below), so a plugin that throws is marked faulted and the
// others carry on.
//
// Threading: the host serialises Configure/Train/LoadModel against everything else. Recognize may
// be called from several threads at once on a trained monitor and must be re-entrant, which is why
// it is const: keep per-call scratch in the caller's Recognition, on the stack or in thread-local
// storage, never in the object.
//
// Allocation: Recognize must not allocate or throw (the hot path, once per detected event);
// scores go into the caller's buffers.

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "pmon/framework/feature_view.h"
#include "pmon/framework/signal.h"
#include "pmon/framework/task_model.h"

namespace pmon {

// Bumped whenever a type or virtual function below changes in any way (2: Recognize is const).
inline constexpr std::uint32_t kMonitorApiVersion = 2;

// What a monitor reads from the stream.
enum SignalNeeds : std::uint32_t {
  kNeedsWrench = 1u << 0,    // F/T samples
  kNeedsMotion = 1u << 1,    // workpiece pose and twist (Sample::motion)
  kNeedsGeometry = 1u << 2,  // the task's polygons
  kNeedsFeatures = 1u << 3,  // the host's feature stage output (EventWindow::features)
};

struct PluginInfo {
  std::string name;         // registry key, e.g. "hmm"; [a-z0-9_]+
  std::string version;      // the plugin's own version, e.g. "1.0.0"
  std::string description;  // one line
  std::uint32_t needs = kNeedsWrench;
  bool needs_training = true;
};

// A read-only view of one detected event: the samples from `onset_index` samples before the
// trigger to the end of the observation window, and the host's features of that window.
struct EventWindow {
  std::span<const Sample> samples;
  int onset_index = 0;  // index into samples of the trigger (the labelled onset in datasets)
  double sample_rate_hz = 0.0;
  FeatureView features;
  // Planar commanded twist (vx, vy, wz) during the window, NaN when unknown.
  double commanded[3] = {kNaN, kNaN, kNaN};
};

struct LabelledWindow {
  EventWindow window;
  int event = -1;  // index into the task's events
};

struct TrainingSet {
  std::span<const LabelledWindow> examples;
};

struct ModelTrainReport {
  std::string event;  // event name (one model per event), or "" for a single model
  int examples = 0;
  int iterations = 0;
  double final_score = 0.0;        // e.g. the training-set mean log-likelihood
  std::vector<double> scores;      // per iteration
  bool converged = false;
};

struct TrainReport {
  double seconds = 0.0;
  std::vector<ModelTrainReport> models;
  std::string summary;  // one human-readable line
};

// The caller sizes log_scores to admissible.size() before calling Recognize.
struct Recognition {
  std::span<double> log_scores;  // per admissible event, same order; -inf where impossible
  int best = -1;                 // index into the admissible span
  double confidence = 0.0;       // P_best / Σ P over the admissible set (eq. 18), in (0, 1]
  std::int64_t compute_ns = 0;
};

enum class RecognizeCode : int {
  kOk = 0,
  kNotTrained,  // no model
  kBadInput,    // window too short, wrong feature size, non-finite values, unknown event index
  kInternal,    // the plugin's own failure (numerical breakdown); the host marks it faulted
  // Produced by the host only, never by a plugin (so plugins of this API version need no rebuild):
  // a plugin run out of process (services/plugin_host, docs/isolation.md) whose process is down or
  // restarting, or whose call outlived its deadline. The monitor did not run; fusion leaves it out
  // and the guard does not mark it faulted (the proxy recovers on its own).
  kUnavailable,
  kDeadlineExceeded,
};
// True for the host-only codes above: the monitor gave no answer because it could not be reached.
inline bool Unreachable(RecognizeCode c) {
  return c == RecognizeCode::kUnavailable || c == RecognizeCode::kDeadlineExceeded;
}
const char* RecognizeCodeName(RecognizeCode c);

class MonitorPlugin {
 public:
  virtual ~MonitorPlugin() = default;

  virtual PluginInfo Info() const = 0;

  // `json` is the plugin's own configuration object ("{}" for defaults). Validates every field;
  // errors are INVALID_ARGUMENT naming the field, the value and the violated constraint. `task`
  // outlives the plugin's use of it (the host keeps it alive).
  virtual absl::Status Configure(std::string_view json, const TaskModel& task) = 0;

  // Called only once configured (the host checks). Learns from labelled windows of the configured
  // task. Monitors without training return an empty report.
  virtual absl::StatusOr<TrainReport> Train(const TrainingSet& set) = 0;

  virtual bool trained() const = 0;

  // Scores each admissible event (indices into the task's events) for one window.
  // Called only when trained (the host checks); re-entrant (see Threading).
  virtual RecognizeCode Recognize(const EventWindow& window, std::span<const int> admissible,
                                  Recognition& out) const = 0;

  // The model as bytes, versioned and checksummed (model_blob.h); LoadModel rejects a corrupt,
  // truncated or foreign blob with DATA_LOSS or INVALID_ARGUMENT and keeps the previous model.
  virtual absl::StatusOr<std::string> SaveModel() const = 0;
  virtual absl::Status LoadModel(std::string_view bytes) = 0;
};

// Confidence of eq. 18 from log scores, through log-sum-exp: exp(s_best − logsumexp(s)).
// Returns the index of the best score (−1 if all are −inf or the span is empty).
int ArgmaxConfidence(std::span<const double> log_scores, double* confidence);

}  // namespace pmon
