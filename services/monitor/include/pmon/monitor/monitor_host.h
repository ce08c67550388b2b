#pragma once
// The monitor host: the domain side of the monitor server (DESIGN §7), with no gRPC in it. It
// owns the task, the plugin registry (plugins loaded by name from the configured directories
// only), the model store, training, the fusion's calibration and policy, per-stream and
// per-plugin counters, and the health flag. The gRPC service (src/monitor_service.cc) converts
// requests into these calls and their answers into messages (src/proto_convert.cc).
//
// Models. Training builds a fresh plugin instance, trains it and swaps it in; streams keep the old
// model until their next window. Models live in <model_dir>/<plugin>.pmodel, written atomically
// (framework/atomic_file.h), and are loaded with the plugin when present.
//
// Fusion (docs/monitor.md, docs/fusion.md). Verdicts fuse the monitors with the plain product rule
// until a calibrated fusion model (framework/fusion.h) is installed: at start from a JSON file
// (InstallFusion), or by Calibrate on a held-out dataset. The model's monitors are mapped onto
// the host's (alphabetical) monitor set by name once, at install; a loaded plugin the model does
// not know, or a model monitor that is not loaded, is FAILED_PRECONDITION naming it, and while a
// model is installed Load/Unload calls that would break that match are refused the same way
// (switch to "product" first). Each stream keeps its own HostFusion and picks up a newly
// installed fusion between windows.
//
// Health: serving iff at least one plugin is loaded and every loaded plugin is trained; the
// `on_health` callback hears every change of it (the server maps it onto grpc.health.v1).
//
// Observability: the host logs loads, trainings, plugin faults, health changes and each Monitor
// stream's end with its counters (services/common logging.h); Record keeps the last verdicts and
// window for the status page (verdict_trail.h) and the server-side latency in a histogram — both
// allocation-free. Metrics are collected from Stats() at scrape time (src/host_metrics.cc).
//
// Threading: every public method may be called from any thread. Load/Unload/Train/PutModel/
// Calibrate are serialised among themselves; reads (Current, CurrentFusion, Stats, counters) do
// not wait for a training to finish.

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "pmon/framework/dataset.h"
#include "pmon/framework/fusion.h"
#include "pmon/framework/pipeline.h"
#include "pmon/framework/plugin_loader.h"
#include "pmon/framework/task_model.h"
#include "pmon/monitor/early_rule.h"
#include "pmon/monitor/server_config.h"
#include "pmon/novelty/monitor_novelty.h"
#include "pmon/service/data_dirs.h"
#include "pmon/monitor/verdict_trail.h"
#include "prometheus/histogram.h"

namespace pmon::monitor {

// The steady clock, ns: what every server-side latency (Timings.server_ns, Stats) is measured on.
std::int64_t SteadyNowNs();

// ---- What the host reports (converted to pmon.v1 messages at the edge).

struct PluginReport {
  std::string name, version, description;
  std::uint32_t needs = 0;  // SignalNeeds bits
  bool needs_training = true;
  bool trained = false;
  google::protobuf::Struct config;   // the options it was configured with
  std::filesystem::path path;        // the library
  std::filesystem::path model_path;  // empty when none is saved
  std::uint64_t recognitions = 0, faults = 0;
  std::string last_fault;
  std::optional<IsolationReport> isolation;  // out of process only (plugin_isolation.h)
};

struct StreamReport {
  std::uint64_t id = 0;
  std::string peer;
  int state = 0;  // task state index
  std::uint64_t batches = 0, samples = 0, events = 0, verdicts = 0, gaps = 0, missing = 0,
                queued = 0;
  std::uint64_t unknown = 0;  // verdicts that came out `unknown`
  double worst_novelty = 0;
  std::uint64_t motion_starts = 0;  // MotionStart messages
};

struct FusionReport {
  std::string policy;  // "product" when no calibrated model is installed
  bool calibrated = false;
  std::string source, message;
  std::vector<std::string> monitors;
  std::vector<double> mean_compute_us;
};

struct LatencyReport {
  std::uint64_t count = 0;
  double p50_us = 0, p99_us = 0, max_us = 0;
};

// Training runs of one plugin since the server started (kept across unloads).
struct TrainingReport {
  std::string plugin;
  std::uint64_t ok = 0, failed = 0;
  double last_seconds = 0;  // wall time of the last run, received → done or failed
};

struct HostStats {
  double uptime_s = 0;
  std::string task, feature_stage;
  bool serving = false;  // the health flag
  std::uint64_t streams_active = 0, streams_total = 0, streams_rejected = 0;
  std::uint64_t events_total = 0, verdicts_total = 0;
  std::uint64_t verdicts_without_event = 0;  // of verdicts_total: no monitor gave an answer
  std::vector<TrainingReport> trainings;
  std::vector<StreamReport> streams;
  std::vector<PluginReport> plugins;
  std::optional<LatencyReport> latency;  // absent until a verdict was recorded
  FusionReport fusion;
};

// One stage of a training ("received", "windows", "training", "done").
struct TrainStep {
  std::string stage, message;
  int examples = 0;
  double seconds = 0;  // training time reported by the plugin
  std::vector<ModelTrainReport> models;
  std::filesystem::path model_path;
  bool done = false;
  std::string fusion;  // on "done": the fusion in effect and whether it predates this model
};
using TrainProgressFn = std::function<void(const TrainStep&)>;

struct CalibrateRequest {
  std::filesystem::path dataset_path;  // empty: switch the policy only
  std::string policy;                  // "" = "controller" with a dataset
  std::optional<v1::FusionOptions> options;  // fusion options (absent: the defaults)
  bool save_model = false;             // write <model_dir>/fusion.json
};

struct CalibrateResult {
  std::string fusion;       // the fusion now in effect, described
  int windows = 0;          // calibration windows used (0: policy switched only)
  std::string summary;      // each monitor alone on the calibration set
  std::filesystem::path model_path;  // where the model was saved, if it was
};

// A plugin as hosted. `plugin` and `last_fault` are guarded by the host.
struct HostedPlugin {
  std::string name;
  google::protobuf::Struct config;  // the plugin's options, as given
  std::filesystem::path path;
  PluginInfo info;
  std::shared_ptr<MonitorPlugin> plugin;
  // Its prefix scorers for early verdicts (host_early.cc), made from `prefix_of`.
  std::shared_ptr<MonitorPlugin> prefix_of;
  std::vector<std::shared_ptr<MonitorPlugin>> prefix;
  std::atomic<std::uint64_t> recognitions{0};
  std::atomic<std::uint64_t> faults{0};
  std::string last_fault;
};

// One open Monitor stream's counters, written by its stream, read by Stats.
struct StreamCounters {
  std::uint64_t id = 0;
  std::string peer;
  std::atomic<std::uint64_t> batches{0}, samples{0}, events{0}, verdicts{0}, gaps{0}, missing{0},
      queued{0};
  std::atomic<int> state{0};
  std::atomic<std::uint64_t> unknown{0};
  std::atomic<double> worst_novelty{0.0};
  std::atomic<std::uint64_t> motion_starts{0};
};

// The fusion as installed (immutable once built).
struct InstalledFusion {
  std::shared_ptr<const FusionModel> model;  // null: the plain product rule
  std::optional<PolicyFusion> fusion;        // resolved against the monitor set; shared
  // The novelty calibration of the same Calibrate (null: none; verdicts then carry no novelty).
  std::shared_ptr<const novelty::MonitorNovelty> novelty;
  // The early verdicts' stopping rule of the same Calibrate (null: none; early_rule.h).
  std::shared_ptr<const EarlyRule> early;
  std::string source;                        // where the model came from
  std::string message;                       // e.g. why the product rule is in use
  std::string Policy() const { return fusion ? fusion->name() : "product"; }
  std::string Describe() const;
};

// The fusion one stream (or one Recognize call) uses: the installed PolicyFusion, or the product
// rule. Not thread-safe (Refresh swaps what it points to); Refresh between windows.
class HostFusion final : public Fusion {
 public:
  void Refresh(const std::shared_ptr<const InstalledFusion>& installed);
  std::string name() const override;
  void Fuse(std::span<const MonitorAnswer> outputs, FusedVerdict& out) const override;
  void FuseInState(int state, std::span<const MonitorAnswer> outputs,
                   FusedVerdict& out) const override;
  bool sequential() const override;
  void Decide(int state, int num_monitors,
              const std::function<const MonitorAnswer&(int monitor)>& run,
              FusedVerdict& out) const override;

 private:
  std::shared_ptr<const InstalledFusion> installed_;  // keeps *policy_ alive
  const PolicyFusion* policy_ = nullptr;              // null: the product rule
  ProductFusion product_;
};

class MonitorHost {
 public:
  // `config` must be valid (ValidateServerConfig), `detector` its MakeDetector.
  MonitorHost(ServerConfig config, TaskModel task, DetectorConfig detector);

  const ServerConfig& config() const { return config_; }
  const TaskModel& task() const { return task_; }
  const DetectorConfig& detector() const { return detector_; }
  // Called (from the caller's thread) with the health flag now and whenever it may have changed.
  void set_on_health(std::function<void(bool serving)> on_health);

  // The feature stage every stream and training uses (a fresh instance per caller).
  absl::StatusOr<std::unique_ptr<FeatureStage>> MakeStage() const;
  std::shared_ptr<const MonitorSet> Current() const;
  std::shared_ptr<const InstalledFusion> CurrentFusion() const;
  // FAILED_PRECONDITION unless some plugin is loaded and all are trained.
  absl::Status ReadyToRecognize() const;

  // ---- Registry and models (monitor_host.cc).
  // `config`: the plugin's own options (ConfigurePlugin); a bad one is the plugin's error.
  absl::StatusOr<PluginReport> Load(const std::string& name,
                                    const google::protobuf::Struct& config);
  absl::Status Unload(const std::string& name);
  // NOT_FOUND unless `name` is loaded.
  absl::Status CheckLoaded(const std::string& name) const;
  std::vector<PluginReport> ListLoaded() const;
  std::vector<std::string> Available() const;
  // Trains a fresh instance of a loaded plugin on `dataset` and swaps it in. `progress` hears each
  // stage; `cancelled` is polled between them. The returned step is the "done" one.
  absl::StatusOr<TrainStep> Train(const std::string& name, const Dataset& dataset, bool save,
                                  const TrainProgressFn& progress,
                                  const std::function<bool()>& cancelled);
  absl::StatusOr<std::string> GetModel(const std::string& name) const;
  absl::StatusOr<PluginReport> PutModel(const std::string& name, std::string_view blob, bool save);

  // ---- Files a client names (TrainStart and CalibrateRequest dataset_path).
  // Only inside these directories (services/common data_dirs.h); none until set: every name is
  // refused. Set once, before serving.
  void set_data_dirs(service::DataDirs dirs) { data_dirs_ = std::move(dirs); }
  // The dataset file `name` from the data directories; `field` names the request field. A
  // forbidden and a missing name are the same NOT_FOUND; then ReadDataset's errors.
  absl::StatusOr<Dataset> ReadClientDataset(std::string_view field, const std::string& name) const;

  // ---- Fusion (host_fusion.cc).
  // Installs a calibrated model with a policy, or (model null, policy "product") the plain product
  // rule. Returns the description. INVALID_ARGUMENT for an unknown policy name,
  // FAILED_PRECONDITION naming a monitor that the model and the loaded plugins do not share.
  absl::StatusOr<std::string> InstallFusion(std::shared_ptr<const FusionModel> model,
                                            std::string_view policy, std::string source,
                                            std::string message = "");
  // With a dataset: runs every loaded plugin (all must be trained) on its windows, calibrates the
  // fusion (framework/fusion_calibration.h) and installs `policy` ("" = "controller"). Without
  // one: switches the policy on the installed calibration ("product" always works; another needs
  // a calibrated model: FAILED_PRECONDITION). A bad request changes nothing.
  absl::StatusOr<CalibrateResult> Calibrate(const CalibrateRequest& request);
  FusionReport Fusion() const;

  // ---- Streams and counters.
  // Stream admission: null when max_streams streams are open.
  std::shared_ptr<StreamCounters> OpenStream(const std::string& peer);
  void CloseStream(std::uint64_t id);
  void CountEvent() { events_total_.fetch_add(1); }
  // Counts a verdict's monitor outcomes and its server-side latency; keeps it, with the window's
  // samples when given, for the status page. Allocation-free unless a plugin faulted (logged).
  void Record(const PipelineVerdict& verdict, std::int64_t server_ns,
              std::span<const Sample> window = {}, std::uint64_t stream = 0);
  HostStats Stats() const;
  const VerdictTrail& trail() const { return trail_; }
  // Server-side latency (batch received → verdict sent), seconds, as a Prometheus histogram.
  prometheus::ClientMetric LatencyHistogram() const { return latency_histogram_.Collect(); }

 private:
  absl::StatusOr<TrainStep> TrainOnce(const std::string& name, const Dataset& dataset, bool save,
                                      const TrainProgressFn& progress,
                                      const std::function<bool()>& cancelled);
  PluginReport Report(const HostedPlugin& h) const;
  std::filesystem::path ModelPath(const std::string& name) const;
  absl::Status SaveModelFile(const std::string& name, std::string_view blob);
  absl::StatusOr<std::shared_ptr<HostedPlugin>> Find(const std::string& name) const;
  absl::StatusOr<WindowSet> Windows(const Dataset& dataset, FeatureStage& stage,
                                    bool training) const;
  absl::Status CheckRate(const Dataset& dataset, std::string_view what) const;
  std::vector<std::string> NamesLocked() const;  // mu_ held; the monitor set's order
  absl::StatusOr<std::string> InstallFusionLocked(
      std::shared_ptr<const FusionModel> model, std::string_view policy, std::string source,
      std::string message, std::shared_ptr<const novelty::MonitorNovelty> novelty = nullptr);
  std::string NoteRetrainedLocked(const std::string& plugin);
  // Early verdicts (host_early.cc): fits the rule on Calibrate's windows for the fusion just
  // installed and installs it beside it; returns the fusion's description. Takes mu_.
  std::string InstallEarlyLocked(std::span<const LabelledWindow> windows, FeatureStage& stage);
  // `h`'s prefix scorers, made again when its plugin changed (under mu_).
  std::vector<std::shared_ptr<MonitorPlugin>> PrefixScorersLocked(HostedPlugin& h);
  void RebuildSetLocked();
  void UpdateHealth();

  ServerConfig config_;
  service::DataDirs data_dirs_;
  TaskModel task_;
  DetectorConfig detector_;
  PluginLoader loader_;
  std::function<void(bool)> on_health_;
  std::mutex admin_mu_;  // serialises Load / Unload / Train / PutModel / Calibrate
  mutable std::mutex mu_;
  std::map<std::string, std::shared_ptr<HostedPlugin>> plugins_;
  std::shared_ptr<const MonitorSet> set_;
  std::shared_ptr<const InstalledFusion> fusion_;  // under mu_; never null
  std::vector<std::int64_t> latencies_;
  std::size_t latency_next_ = 0;
  std::atomic<std::uint64_t> events_total_{0}, verdicts_total_{0}, verdicts_without_event_{0};
  std::map<std::string, TrainingReport> trainings_;  // under mu_
  std::atomic<int> serving_{-1};                     // last health flag told (-1: none yet)
  VerdictTrail trail_;
  prometheus::Histogram latency_histogram_;
  mutable std::mutex streams_mu_;
  std::map<std::uint64_t, std::shared_ptr<StreamCounters>> streams_;
  std::uint64_t streams_total_ = 0, streams_rejected_ = 0;
  std::int64_t started_ns_;
};

}  // namespace pmon::monitor
