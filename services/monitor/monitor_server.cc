#include "monitor_server.h"

#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/health_check_service_interface.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <deque>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <regex>
#include <thread>

#include "pmon/framework/dataset.h"
#include "pmon/framework/fusion.h"
#include "pmon/framework/pipeline.h"
#include "pmon/framework/plugin_loader.h"
#include "pmon/framework/status.h"
#include "pmon/framework/task_model.h"
#include "pmon/v1/monitor.grpc.pb.h"

namespace pmon::monitor {
namespace fs = std::filesystem;
namespace v1 = pmon::v1;

namespace {

constexpr char kServiceName[] = "pmon.v1.MonitorService";
// Recent server-side latencies kept for GetStats' percentiles.
constexpr std::size_t kLatencyWindow = 8192;

std::int64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

std::vector<std::string> NeedsNames(std::uint32_t needs) {
  std::vector<std::string> out;
  if (needs & kNeedsWrench) out.push_back("wrench");
  if (needs & kNeedsMotion) out.push_back("motion");
  if (needs & kNeedsGeometry) out.push_back("geometry");
  if (needs & kNeedsFeatures) out.push_back("features");
  return out;
}

absl::Status ValidPluginName(const std::string& name) {
  static const std::regex re("[a-z0-9_]+");
  if (!std::regex_match(name, re)) {
    return InvalidField("name", "'" + name + "'", "matches [a-z0-9_]+");
  }
  return absl::OkStatus();
}

// Writes `bytes` to `path` through "<path>.tmp" and a rename, so a reader never sees a partial
// model under the final name.
absl::Status WriteFileAtomically(const fs::path& path, std::string_view bytes) {
  const fs::path tmp = path.string() + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) return absl::UnavailableError("cannot write " + tmp.string());
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    out.flush();
    if (!out) return absl::UnavailableError("write failed: " + tmp.string());
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) return absl::UnavailableError("rename " + tmp.string() + ": " + ec.message());
  return absl::OkStatus();
}

double ThreadCpuUs() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e6 + ts.tv_nsec * 1e-3;
}

std::string JoinNames(std::span<const std::string> v) {
  std::string s;
  for (const auto& n : v) s += (s.empty() ? "" : ", ") + n;
  return "[" + s + "]";
}

absl::StatusOr<std::string> ReadFile(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError("cannot open " + path.string());
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// ToSamples into a buffer the stream keeps, so that a batch allocates only when it is larger than
// any before it.
void BatchToSamples(const v1::SensorBatch& b, std::vector<Sample>* out) {
  const int n = b.stamp_ns_size();
  out->resize(n);
  const google::protobuf::RepeatedField<double>* w[kWrenchAxes] = {&b.fx(), &b.fy(), &b.fz(),
                                                                   &b.tx(), &b.ty(), &b.tz()};
  const google::protobuf::RepeatedField<double>* m[kMotionAxes] = {&b.x(),  &b.y(),  &b.theta(),
                                                                   &b.vx(), &b.vy(), &b.wz()};
  for (int i = 0; i < n; ++i) {
    Sample& s = (*out)[i];
    s.stamp_ns = b.stamp_ns(i);
    for (int a = 0; a < kWrenchAxes; ++a) s.wrench[a] = w[a]->size() == n ? w[a]->Get(i) : kNaN;
    for (int a = 0; a < kMotionAxes; ++a) s.motion[a] = m[a]->size() == n ? m[a]->Get(i) : kNaN;
  }
}

}  // namespace

grpc::Status ToGrpcStatus(const absl::Status& s) {
  static_assert(static_cast<int>(absl::StatusCode::kUnauthenticated) ==
                static_cast<int>(grpc::StatusCode::UNAUTHENTICATED));
  static_assert(static_cast<int>(absl::StatusCode::kDataLoss) ==
                static_cast<int>(grpc::StatusCode::DATA_LOSS));
  if (s.ok()) return grpc::Status::OK;
  return grpc::Status(static_cast<grpc::StatusCode>(s.code()), std::string(s.message()));
}

absl::Status ValidateServerConfig(const ServerConfig& c) {
  if (c.listen.rfind(':') == std::string::npos) {
    return InvalidField("listen", "'" + c.listen + "'", "HOST:PORT");
  }
  if (c.plugin_dirs.empty()) return InvalidField("plugin_dirs", "[]", "at least one directory");
  if (!(c.sample_rate_hz > 0)) return InvalidField("sample_rate_hz", c.sample_rate_hz, "> 0");
  if (c.max_streams < 1) return InvalidField("max_streams", c.max_streams, ">= 1");
  if (c.max_message_bytes < 1024) {
    return InvalidField("max_message_bytes", c.max_message_bytes, ">= 1024");
  }
  if (c.max_queued_responses < 2) {
    return InvalidField("max_queued_responses", c.max_queued_responses,
                        ">= 2 (an event and its verdict)");
  }
  for (const auto& p : c.plugins) PMON_RETURN_IF_ERROR(ValidPluginName(p.name));
  if (c.train_windows != "onset" && c.train_windows != "trigger") {
    return InvalidField("train_windows", "'" + c.train_windows + "'", "onset or trigger");
  }
  for (int off : c.train_window_offsets) {
    if (off < -500 || off > 500) {
      return InvalidField("train_window_offsets", off, "-500 <= offset <= 500 samples");
    }
  }
  return absl::OkStatus();
}

absl::StatusOr<ServerConfig> ReadServerConfig(const fs::path& path, ServerConfig c) {
  PMON_ASSIGN_OR_RETURN(std::string text, ReadFile(path));
  auto j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) {
    return absl::InvalidArgumentError(path.string() + ": not a JSON object");
  }
  auto json_text = [](const nlohmann::json& v) {
    return v.is_string() ? v.get<std::string>() : v.dump();
  };
  for (auto& [k, v] : j.items()) {
    const std::string field = path.filename().string() + ": " + k;
    try {
      if (k == "listen") {
        c.listen = v.get<std::string>();
      } else if (k == "plugin_dirs") {
        c.plugin_dirs.clear();
        for (const auto& d : v) c.plugin_dirs.emplace_back(d.get<std::string>());
      } else if (k == "model_dir") {
        c.model_dir = v.get<std::string>();
      } else if (k == "task") {
        c.task_file = v.get<std::string>();
      } else if (k == "features") {
        c.features_json = json_text(v);
      } else if (k == "detector") {
        c.detector_json = json_text(v);
      } else if (k == "sample_rate_hz") {
        c.sample_rate_hz = v.get<double>();
      } else if (k == "plugins") {
        c.plugins.clear();
        for (const auto& p : v) {
          PluginSpec s;
          s.name = p.at("name").get<std::string>();
          if (p.contains("config")) s.config_json = json_text(p["config"]);
          c.plugins.push_back(s);
        }
      } else if (k == "max_streams") {
        c.max_streams = v.get<int>();
      } else if (k == "max_message_bytes") {
        c.max_message_bytes = v.get<int>();
      } else if (k == "max_queued_responses") {
        c.max_queued_responses = v.get<int>();
      } else if (k == "fusion") {
        c.fusion_file = v.get<std::string>();
      } else if (k == "policy") {
        c.fusion_policy = v.get<std::string>();
      } else if (k == "train_windows") {
        c.train_windows = v.get<std::string>();
      } else if (k == "train_window_offsets") {
        c.train_window_offsets = v.get<std::vector<int>>();
      } else {
        return InvalidField(field, v.dump(), "a known key (see pmon-monitor --help)");
      }
    } catch (const nlohmann::json::exception& e) {
      return InvalidField(field, v.dump(), std::string("the right type: ") + e.what());
    }
  }
  return c;
}

// ---------------------------------------------------------------------------------------------
// Fusion as installed in the host (immutable once built) and as each stream runs it.

struct InstalledFusion {
  std::shared_ptr<const FusionModel> model;  // null: the plain product rule
  std::optional<PolicyFusion> fusion;        // resolved against the monitor set; copied per user
  std::string source;                        // where the model came from
  std::string message;                       // e.g. why the product rule is in use
  std::string Policy() const { return fusion ? fusion->name() : "product"; }
};

// The fusion one stream (or one Recognize call) uses: its own copy of the installed PolicyFusion
// (PolicyFusion is not thread-safe: it writes its scratch), or the product rule. Not thread-safe;
// Refresh between windows.
class HostFusion final : public Fusion {
 public:
  void Refresh(const std::shared_ptr<const InstalledFusion>& f) {
    if (f == installed_) return;
    installed_ = f;
    policy_.reset();
    if (f && f->fusion) policy_.emplace(*f->fusion);  // allocates its scratch, once per install
  }
  std::string name() const override { return policy_ ? policy_->name() : product_.name(); }
  void Fuse(std::span<const MonitorOutput> outputs, FusedVerdict& out) const override {
    product_.Fuse(outputs, out);
  }
  void FuseInState(int state, std::span<const MonitorOutput> outputs,
                   FusedVerdict& out) const override {
    if (policy_) {
      policy_->FuseInState(state, outputs, out);
    } else {
      product_.Fuse(outputs, out);
    }
  }
  bool sequential() const override { return policy_ && policy_->sequential(); }
  void Decide(int state, int num_monitors,
              const std::function<const MonitorOutput&(int monitor)>& run,
              FusedVerdict& out) const override {
    if (policy_) policy_->Decide(state, num_monitors, run, out);
  }

 private:
  std::shared_ptr<const InstalledFusion> installed_;
  std::optional<PolicyFusion> policy_;
  ProductFusion product_;
};

// ---------------------------------------------------------------------------------------------
// The host: task, plugins, models, counters. Internally synchronised.

struct HostedPlugin {
  std::string name;
  std::string config_json;
  fs::path path;
  PluginInfo info;
  std::shared_ptr<MonitorPlugin> plugin;
  std::atomic<std::uint64_t> recognitions{0};
  std::atomic<std::uint64_t> faults{0};
  std::string last_fault;  // under MonitorHost::mu_
};

struct StreamCounters {
  std::uint64_t id = 0;
  std::string peer;
  std::atomic<std::uint64_t> batches{0}, samples{0}, events{0}, verdicts{0}, gaps{0}, missing{0},
      queued{0};
  std::atomic<int> state{0};
};

class MonitorHost {
 public:
  MonitorHost(ServerConfig config, TaskModel task, DetectorConfig detector)
      : config_(std::move(config)),
        task_(std::move(task)),
        detector_(detector),
        loader_(config_.plugin_dirs),
        set_(std::make_shared<MonitorSet>()),
        fusion_(std::make_shared<InstalledFusion>()),
        started_ns_(NowNs()) {
    auto f = std::make_shared<InstalledFusion>();
    f->message = "the plain product rule (no calibrated fusion model installed)";
    fusion_ = std::move(f);
  }

  const ServerConfig& config() const { return config_; }
  const TaskModel& task() const { return task_; }
  const DetectorConfig& detector() const { return detector_; }
  std::shared_ptr<const InstalledFusion> CurrentFusion() const {
    std::lock_guard<std::mutex> l(mu_);
    return fusion_;
  }
  void set_health(grpc::HealthCheckServiceInterface* h) {
    health_ = h;
    UpdateHealth();
  }

  absl::StatusOr<std::unique_ptr<FeatureStage>> MakeStage() const {
    return MakeFeatureStage(config_.features_json, config_.sample_rate_hz);
  }
  // Training/calibration windows, cut where config_.train_windows says; training sets get the
  // shifted copies of config_.train_window_offsets.
  absl::StatusOr<WindowSet> Windows(const Dataset& dataset, FeatureStage& stage,
                                    bool training) const {
    WindowPlacement placement;
    if (config_.train_windows == "trigger") placement.detector = &detector_;
    if (training) placement.extra_offsets = config_.train_window_offsets;
    return BuildWindows(dataset, task_, stage, detector_.pretrigger_samples, placement);
  }

  std::shared_ptr<const MonitorSet> Current() const {
    std::lock_guard<std::mutex> l(mu_);
    return set_;
  }

  fs::path ModelPath(const std::string& name) const {
    return config_.model_dir.empty() ? fs::path() : config_.model_dir / (name + ".pmodel");
  }

  absl::StatusOr<v1::PluginStatus> Load(const std::string& name, std::string config_json) {
    PMON_RETURN_IF_ERROR(ValidPluginName(name));
    if (config_json.empty()) config_json = "{}";
    std::lock_guard<std::mutex> admin(admin_mu_);
    {
      std::lock_guard<std::mutex> l(mu_);
      if (plugins_.count(name)) {
        return absl::AlreadyExistsError("plugin '" + name + "' is already loaded");
      }
      if (const auto& m = fusion_->model;
          m && std::find(m->monitors().begin(), m->monitors().end(), name) == m->monitors().end()) {
        return absl::FailedPreconditionError(
            "plugin '" + name + "' is not a monitor of the installed fusion model (policy " +
            fusion_->Policy() + ", monitors " + JoinNames(m->monitors()) +
            "): switch to the product rule first (Train with fusion_policy \"product\"), then "
            "load it and calibrate again");
      }
    }
    PMON_ASSIGN_OR_RETURN(LoadedPlugin lp, loader_.LoadByName(name));
    auto h = std::make_shared<HostedPlugin>();
    h->name = name;
    h->config_json = config_json;
    h->path = lp.path;
    h->info = lp.info;
    GuardedMonitor g(lp.plugin);
    PMON_RETURN_IF_ERROR(g.Configure(config_json, task_));
    const fs::path model = ModelPath(name);
    if (!model.empty() && fs::exists(model)) {
      absl::StatusOr<std::string> blob = ReadFile(model);
      absl::Status s = blob.ok() ? g.LoadModel(*blob) : blob.status();
      if (!s.ok()) {
        h->last_fault =
            "saved model " + model.string() + " not loaded: " + std::string(s.message());
        std::cerr << "pmon-monitor: " << h->last_fault << "\n";
      }
    }
    h->plugin = lp.plugin;
    {
      std::lock_guard<std::mutex> l(mu_);
      plugins_[name] = h;
      RebuildSetLocked();
    }
    UpdateHealth();
    return Status(*h);
  }

  absl::Status Unload(const std::string& name) {
    std::lock_guard<std::mutex> admin(admin_mu_);
    {
      std::lock_guard<std::mutex> l(mu_);
      if (!plugins_.count(name)) return absl::NotFoundError("plugin '" + name + "' is not loaded");
      if (const auto& m = fusion_->model;
          m && std::find(m->monitors().begin(), m->monitors().end(), name) != m->monitors().end()) {
        return absl::FailedPreconditionError(
            "plugin '" + name + "' is a monitor of the installed fusion model (policy " +
            fusion_->Policy() + ", monitors " + JoinNames(m->monitors()) +
            "): switch to the product rule first (Train with fusion_policy \"product\")");
      }
      plugins_.erase(name);
      RebuildSetLocked();
    }
    UpdateHealth();
    return absl::OkStatus();
  }

  absl::StatusOr<std::shared_ptr<HostedPlugin>> Find(const std::string& name) const {
    std::lock_guard<std::mutex> l(mu_);
    auto it = plugins_.find(name);
    if (it == plugins_.end()) return absl::NotFoundError("plugin '" + name + "' is not loaded");
    return it->second;
  }

  // Trains a fresh instance of a loaded plugin on `dataset` and swaps it in. `progress` reports
  // stages; `cancelled` is polled between them.
  absl::StatusOr<v1::TrainProgress> Train(const std::string& name, const Dataset& dataset,
                                          bool save,
                                          const std::function<void(v1::TrainProgress)>& progress,
                                          const std::function<bool()>& cancelled) {
    std::lock_guard<std::mutex> admin(admin_mu_);
    PMON_ASSIGN_OR_RETURN(std::shared_ptr<HostedPlugin> h, Find(name));
    if (std::abs(dataset.header.sample_rate_hz() - config_.sample_rate_hz) >
        1e-9 * config_.sample_rate_hz) {
      return absl::FailedPreconditionError(
          "dataset sample_rate_hz = " + std::to_string(dataset.header.sample_rate_hz()) +
          " but the server runs at " + std::to_string(config_.sample_rate_hz) + " Hz");
    }
    PMON_ASSIGN_OR_RETURN(std::unique_ptr<FeatureStage> stage, MakeStage());
    PMON_ASSIGN_OR_RETURN(WindowSet windows, Windows(dataset, *stage, /*training=*/true));
    v1::TrainProgress p;
    p.set_stage("windows");
    p.set_examples(static_cast<int>(windows.windows.size()));
    p.set_message(std::to_string(windows.windows.size()) + " windows, features " + stage->name() +
                  " " + std::to_string(stage->frames()) + "x" + std::to_string(stage->dim()));
    progress(p);
    if (cancelled()) return absl::CancelledError("training cancelled by the client");
    PMON_ASSIGN_OR_RETURN(LoadedPlugin lp, loader_.LoadByName(name));
    GuardedMonitor g(lp.plugin);
    PMON_RETURN_IF_ERROR(g.Configure(h->config_json, task_));
    p.set_stage("training");
    p.set_message("training " + name + " on " + std::to_string(windows.windows.size()) +
                  " examples");
    progress(p);
    PMON_ASSIGN_OR_RETURN(TrainReport report, g.Train(TrainingSet{windows.windows}));
    if (!g.trained()) {
      return absl::InternalError("plugin '" + name + "' reports untrained after Train");
    }
    if (cancelled()) return absl::CancelledError("training cancelled by the client");
    v1::TrainProgress done;
    done.set_examples(static_cast<int>(windows.windows.size()));
    done.set_seconds(report.seconds);
    for (const auto& m : report.models) {
      auto* r = done.add_models();
      r->set_event(m.event);
      r->set_examples(m.examples);
      r->set_iterations(m.iterations);
      r->set_final_score(m.final_score);
      for (double s : m.scores) r->add_scores(s);
      r->set_converged(m.converged);
    }
    if (save) {
      PMON_ASSIGN_OR_RETURN(std::string blob, g.SaveModel());
      PMON_RETURN_IF_ERROR(SaveModelFile(name, blob));
      done.set_model_path(ModelPath(name).string());
    }
    {
      std::lock_guard<std::mutex> l(mu_);
      h->plugin = lp.plugin;
      h->last_fault.clear();
      RebuildSetLocked();
    }
    UpdateHealth();
    done.set_stage("done");
    done.set_message(report.summary);
    done.set_done(true);
    return done;
  }

  absl::Status SaveModelFile(const std::string& name, std::string_view blob) {
    if (config_.model_dir.empty()) {
      return absl::FailedPreconditionError("no model directory configured (--model-dir)");
    }
    std::error_code ec;
    fs::create_directories(config_.model_dir, ec);
    return WriteFileAtomically(ModelPath(name), blob);
  }

  absl::StatusOr<std::string> GetModel(const std::string& name) {
    PMON_ASSIGN_OR_RETURN(std::shared_ptr<HostedPlugin> h, Find(name));
    std::shared_ptr<MonitorPlugin> plugin;
    {
      std::lock_guard<std::mutex> l(mu_);
      plugin = h->plugin;
    }
    GuardedMonitor g(plugin);
    if (!g.trained()) return absl::FailedPreconditionError("plugin '" + name + "' is not trained");
    return g.SaveModel();
  }

  absl::StatusOr<v1::PluginStatus> PutModel(const std::string& name, const std::string& blob,
                                            bool save) {
    std::lock_guard<std::mutex> admin(admin_mu_);
    PMON_ASSIGN_OR_RETURN(std::shared_ptr<HostedPlugin> h, Find(name));
    PMON_ASSIGN_OR_RETURN(LoadedPlugin lp, loader_.LoadByName(name));
    GuardedMonitor g(lp.plugin);
    PMON_RETURN_IF_ERROR(g.Configure(h->config_json, task_));
    PMON_RETURN_IF_ERROR(g.LoadModel(blob));
    if (save) PMON_RETURN_IF_ERROR(SaveModelFile(name, blob));
    {
      std::lock_guard<std::mutex> l(mu_);
      h->plugin = lp.plugin;
      h->last_fault.clear();
      RebuildSetLocked();
    }
    UpdateHealth();
    return Status(*h);
  }

  // ---- Fusion.

  // Installs a calibrated model with a policy, or (model null, policy "product") the plain product
  // rule. The model's monitors are mapped onto the loaded plugins by name here, once. Returns the
  // description (TrainProgress.fusion). Errors: INVALID_ARGUMENT for an unknown policy name,
  // FAILED_PRECONDITION naming a monitor that the model and the loaded plugins do not share.
  absl::StatusOr<std::string> InstallFusion(std::shared_ptr<const FusionModel> model,
                                            std::string_view policy_name, std::string source,
                                            std::string message = "") {
    std::lock_guard<std::mutex> admin(admin_mu_);
    return InstallFusionLocked(std::move(model), policy_name, std::move(source),
                               std::move(message));
  }

  // The checks of a Train call's fusion fields, before anything is trained (so a bad request
  // changes nothing). `plugin` is the plugin the call trains ("" none).
  absl::Status CheckFusionRequest(const v1::TrainStart& start) const {
    std::vector<std::string> names;
    std::shared_ptr<const InstalledFusion> installed;
    {
      std::lock_guard<std::mutex> l(mu_);
      names = NamesLocked();
      installed = fusion_;
    }
    if (!start.fusion_policy().empty()) {
      if (auto p = ParsePolicy(start.fusion_policy(), names); !p.ok()) {
        return absl::InvalidArgumentError("fusion_policy: " + std::string(p.status().message()));
      }
    }
    if (auto o = ParseFusionOptions(start.fusion_config_json(), names); !o.ok()) {
      return absl::InvalidArgumentError("fusion_config_json: " + std::string(o.status().message()));
    }
    if (start.calibration_dataset_path().empty()) {
      if (!start.fusion_policy().empty() && start.fusion_policy() != "product" &&
          !installed->model) {
        return absl::FailedPreconditionError(
            "fusion_policy = '" + start.fusion_policy() +
            "' needs a calibrated fusion model: give calibration_dataset_path (or start the "
            "server with --fusion FILE)");
      }
      if (!start.fusion_config_json().empty()) {
        return absl::InvalidArgumentError(
            "fusion_config_json is given without calibration_dataset_path: the options apply to "
            "a calibration");
      }
      return absl::OkStatus();
    }
    if (names.empty()) return absl::FailedPreconditionError("calibration: no plugin loaded");
    if (names.size() > static_cast<std::size_t>(kMaxFusionMonitors)) {
      return absl::FailedPreconditionError("calibration: " + std::to_string(names.size()) +
                                           " plugins loaded, the fusion takes at most " +
                                           std::to_string(kMaxFusionMonitors));
    }
    for (const auto& n : names) {
      if (n == start.plugin()) continue;  // trained by this call first
      PMON_ASSIGN_OR_RETURN(std::shared_ptr<HostedPlugin> h, Find(n));
      std::shared_ptr<MonitorPlugin> plugin;
      {
        std::lock_guard<std::mutex> l(mu_);
        plugin = h->plugin;
      }
      if (!GuardedMonitor(plugin).trained()) {
        return absl::FailedPreconditionError(
            "calibration needs every loaded plugin trained; plugin '" + n +
            "' has no trained model (train it first, or unload it)");
      }
    }
    return absl::OkStatus();
  }

  // After a Train call's training: calibrates on `calibration` (when given) and installs the
  // chosen policy, or switches policy on the installed model, or leaves the fusion as it is.
  // Returns the description of the fusion now in effect.
  absl::StatusOr<std::string> ApplyFusion(const v1::TrainStart& start, const Dataset* calibration,
                                          bool trained,
                                          const std::function<void(v1::TrainProgress)>& progress) {
    std::lock_guard<std::mutex> admin(admin_mu_);
    std::shared_ptr<const InstalledFusion> installed;
    {
      std::lock_guard<std::mutex> l(mu_);
      installed = fusion_;
    }
    if (calibration == nullptr) {
      if (start.fusion_policy().empty()) {
        if (!installed->model) {
          return std::string("product: the plain product rule (no calibration set given)");
        }
        // Keep the installed calibration, but say that it predates the model just trained.
        std::string msg = installed->message;
        if (trained) {
          msg = "kept; its calibration predates the model of '" + start.plugin() +
                "' trained by this call (give calibration_dataset_path to recalibrate)";
        }
        auto f = std::make_shared<InstalledFusion>(*installed);
        f->message = msg;
        {
          std::lock_guard<std::mutex> l(mu_);
          fusion_ = f;
        }
        return Describe(*f);
      }
      if (start.fusion_policy() == "product") {
        return InstallFusionLocked(nullptr, "product", "",
                                   "the plain product rule (switched by Train: fusion_policy "
                                   "\"product\")");
      }
      return InstallFusionLocked(installed->model, start.fusion_policy(), installed->source,
                                 "policy switched by Train, calibration kept");
    }
    PMON_ASSIGN_OR_RETURN(std::shared_ptr<const MonitorSet> set, TrainedSet());
    std::vector<std::string> names;
    for (const auto& e : set->monitors) names.push_back(e.name);
    PMON_ASSIGN_OR_RETURN(FusionOptions options,
                          ParseFusionOptions(start.fusion_config_json(), names));
    if (std::abs(calibration->header.sample_rate_hz() - config_.sample_rate_hz) >
        1e-9 * config_.sample_rate_hz) {
      return absl::FailedPreconditionError("calibration dataset sample_rate_hz = " +
                                           std::to_string(calibration->header.sample_rate_hz()) +
                                           " but the server runs at " +
                                           std::to_string(config_.sample_rate_hz) + " Hz");
    }
    PMON_ASSIGN_OR_RETURN(std::unique_ptr<FeatureStage> stage, MakeStage());
    PMON_ASSIGN_OR_RETURN(WindowSet windows, Windows(*calibration, *stage, /*training=*/false));
    {
      v1::TrainProgress p;
      p.set_stage("calibrating");
      p.set_examples(static_cast<int>(windows.windows.size()));
      p.set_message("calibrating the fusion of " + JoinNames(names) + " on " +
                    std::to_string(windows.windows.size()) + " windows of " +
                    start.calibration_dataset_path());
      progress(p);
    }
    const int m = static_cast<int>(names.size());
    std::vector<GuardedMonitor> guards;
    for (const auto& e : set->monitors) guards.emplace_back(e.plugin);
    std::vector<CalibrationExample> examples;
    std::vector<double> cost(m, 0.0);
    std::vector<int> right(m, 0);
    std::vector<double> scores;
    for (const LabelledWindow& w : windows.windows) {
      CalibrationExample ex;
      ex.state = task_.event_from(w.event);
      const std::span<const int> adm = task_.Admissible(ex.state);
      ex.truth = static_cast<int>(std::find(adm.begin(), adm.end(), w.event) - adm.begin());
      if (ex.truth >= static_cast<int>(adm.size())) continue;  // not admissible: cannot happen
      for (int j = 0; j < m; ++j) {
        scores.assign(adm.size(), -std::numeric_limits<double>::infinity());
        Recognition r;
        r.log_scores = scores;
        const double t0 = ThreadCpuUs();
        const RecognizeCode code = guards[j].Recognize(w.window, adm, r);
        const double us = ThreadCpuUs() - t0;
        cost[j] += us;
        ex.answers.push_back(MakeAnswer(code, r, us));
        if (ex.answers.back().ok && ex.answers.back().best == ex.truth) ++right[j];
      }
      examples.push_back(std::move(ex));
    }
    if (examples.empty()) {
      return InvalidField("calibration_dataset_path", "'" + start.calibration_dataset_path() + "'",
                          "a dataset with at least one labelled event window");
    }
    for (double& c : cost) c /= static_cast<double>(examples.size());
    PMON_ASSIGN_OR_RETURN(FusionModel model,
                          FusionModel::Calibrate(task_, names, cost, examples, options));
    std::string summary;
    for (int j = 0; j < m; ++j) {
      char buf[96];
      std::snprintf(buf, sizeof buf, "%s%s %.1f %% at %.1f us", j ? ", " : "", names[j].c_str(),
                    100.0 * right[j] / examples.size(), cost[j]);
      summary += buf;
    }
    const std::string policy = start.fusion_policy().empty() ? "controller" : start.fusion_policy();
    auto shared = std::make_shared<const FusionModel>(std::move(model));
    if (start.save_model() && !config_.model_dir.empty()) {
      std::error_code ec;
      fs::create_directories(config_.model_dir, ec);
      PMON_RETURN_IF_ERROR(
          WriteFileAtomically(config_.model_dir / "fusion.json", shared->ToJson()));
      summary += "; model saved to " + (config_.model_dir / "fusion.json").string();
    }
    return InstallFusionLocked(std::move(shared), policy,
                               "Train: calibration on " + start.calibration_dataset_path() + " (" +
                                   std::to_string(examples.size()) + " windows)",
                               "monitors alone on the calibration set: " + summary);
  }

  v1::FusionStatus FusionStatusProto() const {
    std::shared_ptr<const InstalledFusion> f = CurrentFusion();
    v1::FusionStatus s;
    s.set_policy(f->Policy());
    s.set_calibrated(f->model != nullptr);
    s.set_source(f->source);
    s.set_message(f->message);
    if (f->model) {
      for (const auto& n : f->model->monitors()) s.add_monitors(n);
      for (double c : f->model->cost_us()) s.add_mean_compute_us(c);
    }
    return s;
  }

  // FAILED_PRECONDITION unless some plugin is loaded and all are trained.
  absl::Status ReadyToRecognize() const {
    std::lock_guard<std::mutex> l(mu_);
    if (plugins_.empty()) return absl::FailedPreconditionError("no plugin loaded");
    for (const auto& [name, h] : plugins_) {
      if (!GuardedMonitor(h->plugin).trained()) {
        return absl::FailedPreconditionError("plugin '" + name + "' has no trained model");
      }
    }
    return absl::OkStatus();
  }

  // The current monitor set when every plugin in it is trained, else FAILED_PRECONDITION.
  absl::StatusOr<std::shared_ptr<const MonitorSet>> TrainedSet() const {
    PMON_RETURN_IF_ERROR(ReadyToRecognize());
    return Current();
  }

  v1::PluginStatus Status(const HostedPlugin& h) const {
    v1::PluginStatus s;
    s.set_name(h.name);
    s.set_version(h.info.version);
    s.set_description(h.info.description);
    for (const auto& n : NeedsNames(h.info.needs)) s.add_needs(n);
    s.set_needs_training(h.info.needs_training);
    s.set_config_json(h.config_json);
    s.set_path(h.path.string());
    const fs::path model = ModelPath(h.name);
    if (!model.empty() && fs::exists(model)) s.set_model_path(model.string());
    s.set_recognitions(h.recognitions.load());
    s.set_faults(h.faults.load());
    std::shared_ptr<MonitorPlugin> plugin;
    {
      std::lock_guard<std::mutex> l(mu_);
      plugin = h.plugin;
      s.set_last_fault(h.last_fault);
    }
    s.set_trained(GuardedMonitor(plugin).trained());
    return s;
  }

  std::vector<v1::PluginStatus> ListLoaded() const {
    std::vector<std::shared_ptr<HostedPlugin>> all;
    {
      std::lock_guard<std::mutex> l(mu_);
      for (const auto& [n, h] : plugins_) all.push_back(h);
    }
    std::vector<v1::PluginStatus> out;
    for (const auto& h : all) out.push_back(Status(*h));
    return out;
  }

  std::vector<std::string> Available() const { return loader_.Available(); }

  // Counts a verdict's monitor outcomes and its latency.
  void CountEvent() { events_total_.fetch_add(1); }

  void Record(const PipelineVerdict& v, std::int64_t server_ns) {
    verdicts_total_.fetch_add(1);
    std::lock_guard<std::mutex> l(mu_);
    for (const auto& m : v.monitors) {
      auto it = plugins_.find(m.name);
      if (it == plugins_.end()) continue;
      it->second->recognitions.fetch_add(1);
      if (m.faulted || m.code == RecognizeCode::kInternal) {
        it->second->faults.fetch_add(1);
        it->second->last_fault = m.fault.empty() ? RecognizeCodeName(m.code) : m.fault;
      }
    }
    if (latencies_.size() < kLatencyWindow) {
      latencies_.push_back(server_ns);
    } else {
      latencies_[latency_next_++ % kLatencyWindow] = server_ns;
    }
  }

  // Stream admission: false when the limit is reached.
  std::shared_ptr<StreamCounters> OpenStream(const std::string& peer) {
    std::lock_guard<std::mutex> l(streams_mu_);
    if (static_cast<int>(streams_.size()) >= config_.max_streams) {
      ++streams_rejected_;
      return nullptr;
    }
    auto c = std::make_shared<StreamCounters>();
    c->id = ++streams_total_;
    c->peer = peer;
    streams_[c->id] = c;
    return c;
  }
  void CloseStream(std::uint64_t id) {
    std::lock_guard<std::mutex> l(streams_mu_);
    streams_.erase(id);
  }

  v1::Stats Stats() const {
    v1::Stats s;
    s.set_uptime_s((NowNs() - started_ns_) * 1e-9);
    s.set_task(task_.name());
    s.set_feature_stage(config_.features_json);
    {
      std::lock_guard<std::mutex> l(streams_mu_);
      s.set_streams_active(streams_.size());
      s.set_streams_total(streams_total_);
      s.set_streams_rejected(streams_rejected_);
      for (const auto& [id, c] : streams_) {
        auto* st = s.add_streams();
        st->set_id(id);
        st->set_peer(c->peer);
        st->set_state(task_.state(c->state.load()).name());
        st->set_batches(c->batches);
        st->set_samples(c->samples);
        st->set_events(c->events);
        st->set_verdicts(c->verdicts);
        st->set_gaps(c->gaps);
        st->set_missing_samples(c->missing);
        st->set_queued_responses(c->queued);
      }
    }
    *s.mutable_fusion() = FusionStatusProto();
    s.set_verdicts_total(verdicts_total_.load());
    s.set_events_total(events_total_.load());
    for (auto& p : ListLoaded()) *s.add_plugins() = std::move(p);
    std::vector<std::int64_t> lat;
    {
      std::lock_guard<std::mutex> l(mu_);
      lat = latencies_;
    }
    if (!lat.empty()) {
      std::sort(lat.begin(), lat.end());
      auto q = [&](double f) {
        return lat[std::min(lat.size() - 1, static_cast<std::size_t>(f * lat.size()))] * 1e-3;
      };
      s.mutable_server_latency()->set_count(lat.size());
      s.mutable_server_latency()->set_p50_us(q(0.5));
      s.mutable_server_latency()->set_p99_us(q(0.99));
      s.mutable_server_latency()->set_max_us(lat.back() * 1e-3);
    }
    return s;
  }

  void UpdateHealth() {
    if (!health_) return;
    const bool serving = ReadyToRecognize().ok();
    health_->SetServingStatus("", serving);
    health_->SetServingStatus(kServiceName, serving);
  }

 private:
  std::vector<std::string> NamesLocked() const {  // mu_ held; the monitor set's order
    std::vector<std::string> names;
    for (const auto& [n, h] : plugins_) names.push_back(n);
    return names;
  }

  static std::string Describe(const InstalledFusion& f) {
    std::string d = f.Policy();
    if (!f.source.empty()) d += ": " + f.source;
    if (!f.message.empty()) d += (f.source.empty() ? ": " : "; ") + f.message;
    return d;
  }

  absl::StatusOr<std::string> InstallFusionLocked(std::shared_ptr<const FusionModel> model,
                                                  std::string_view policy_name, std::string source,
                                                  std::string message) {
    auto f = std::make_shared<InstalledFusion>();
    if (!model) {
      if (policy_name != "product") {
        return absl::FailedPreconditionError("policy '" + std::string(policy_name) +
                                             "' needs a calibrated fusion model");
      }
      f->message = message.empty() ? "the plain product rule" : std::move(message);
    } else {
      auto policy = ParsePolicy(policy_name, model->monitors());
      if (!policy.ok()) {
        return absl::InvalidArgumentError("fusion_policy: " +
                                          std::string(policy.status().message()));
      }
      std::vector<std::string> names;
      {
        std::lock_guard<std::mutex> l(mu_);
        names = NamesLocked();
      }
      PMON_ASSIGN_OR_RETURN(PolicyFusion pf, PolicyFusion::Create(model, *policy, names));
      f->model = std::move(model);
      f->fusion.emplace(std::move(pf));
      f->source = std::move(source);
      f->message = std::move(message);
    }
    {
      std::lock_guard<std::mutex> l(mu_);
      fusion_ = f;
    }
    return Describe(*f);
  }

  void RebuildSetLocked() {
    auto s = std::make_shared<MonitorSet>();
    for (const auto& [n, h] : plugins_) s->monitors.push_back({n, h->plugin});
    set_ = std::move(s);
  }

  ServerConfig config_;
  TaskModel task_;
  DetectorConfig detector_;
  PluginLoader loader_;
  grpc::HealthCheckServiceInterface* health_ = nullptr;
  std::mutex admin_mu_;  // serialises Load / Unload / Train / PutModel
  mutable std::mutex mu_;
  std::map<std::string, std::shared_ptr<HostedPlugin>> plugins_;
  std::shared_ptr<const MonitorSet> set_;
  std::shared_ptr<const InstalledFusion> fusion_;  // under mu_; never null
  std::vector<std::int64_t> latencies_;
  std::size_t latency_next_ = 0;
  std::atomic<std::uint64_t> events_total_{0}, verdicts_total_{0};
  mutable std::mutex streams_mu_;
  std::map<std::uint64_t, std::shared_ptr<StreamCounters>> streams_;
  std::uint64_t streams_total_ = 0, streams_rejected_ = 0;
  std::int64_t started_ns_;
};

// ---------------------------------------------------------------------------------------------
// Conversions.

void ToProto(const TaskModel& task, const PipelineVerdict& v, std::int64_t server_ns,
             v1::Verdict* out) {
  out->set_event_id(v.event_id);
  out->set_from_state(task.state(v.from_state).name());
  for (int k : v.admissible) out->add_admissible(task.event(k).name());
  if (v.event >= 0) out->set_event(task.event(v.event).name());
  out->set_new_state(task.state(v.new_state).name());
  out->set_confidence(v.confidence);
  for (const auto& m : v.monitors) {
    auto* s = out->add_monitors();
    s->set_plugin(m.name);
    s->set_code(RecognizeCodeName(m.code));
    s->set_faulted(m.faulted);
    s->set_fault(m.fault);
    if (m.best >= 0) s->set_best_event(task.event(v.admissible[m.best]).name());
    s->set_confidence(m.confidence);
    for (double x : m.log_scores) s->add_log_scores(x);
    s->set_compute_ns(m.compute_ns);
  }
  auto* f = out->mutable_fused();
  f->set_rule(v.fusion);
  if (v.fused.best >= 0) f->set_best_event(task.event(v.admissible[v.fused.best]).name());
  f->set_confidence(v.fused.confidence);
  for (double x : v.fused.log_posterior) f->add_log_posterior(x);
  f->set_monitors_used(v.fused.monitors_used);
  auto* t = out->mutable_timings();
  t->set_features_ns(v.features_ns);
  t->set_recognize_ns(v.recognize_ns);
  t->set_fusion_ns(v.fusion_ns);
  t->set_server_ns(server_ns);
  out->set_trigger_stamp_ns(v.trigger_stamp_ns);
  out->set_window_start_stamp_ns(v.window_start_stamp_ns);
  out->set_window_end_stamp_ns(v.window_end_stamp_ns);
  out->set_error(v.error);
}

// ---------------------------------------------------------------------------------------------
// The Monitor stream.

class MonitorStream final
    : public grpc::ServerBidiReactor<v1::MonitorRequest, v1::MonitorResponse> {
 public:
  MonitorStream(MonitorHost* host, grpc::CallbackServerContext* ctx) : host_(host) {
    counters_ = host_->OpenStream(ctx->peer());
    if (!counters_) {
      Finish(grpc::Status(grpc::StatusCode::RESOURCE_EXHAUSTED,
                          "too many concurrent Monitor streams (max_streams = " +
                              std::to_string(host_->config().max_streams) + ")"));
      return;
    }
    auto stage = host_->MakeStage();
    fusion_.Refresh(host_->CurrentFusion());
    absl::StatusOr<std::unique_ptr<Pipeline>> p =
        stage.ok()
            ? Pipeline::Create(
                  &host_->task(), host_->detector(), std::move(*stage),
                  [h = host_] { return h->Current(); }, &fusion_, host_->task().initial_state())
            : absl::StatusOr<std::unique_ptr<Pipeline>>(stage.status());
    if (!p.ok()) {
      Finish(ToGrpcStatus(p.status()));
      return;
    }
    pipeline_ = std::move(*p);
    counters_->state = pipeline_->state();
    sink_.on_event = [this](const EventNotice& n) {
      v1::MonitorResponse r;
      auto* e = r.mutable_event();
      e->set_event_id(n.event_id);
      e->set_trigger_stamp_ns(n.trigger.stamp_ns);
      e->set_sample_index(n.trigger.sample_index);
      e->set_h2(n.trigger.h2);
      e->set_state(host_->task().state(n.state).name());
      counters_->events.fetch_add(1);
      host_->CountEvent();
      Enqueue(std::move(r));
    };
    sink_.on_verdict = [this](PipelineVerdict&& v) {
      const std::int64_t server_ns = NowNs() - batch_received_ns_;
      host_->Record(v, server_ns);
      v1::MonitorResponse r;
      ToProto(host_->task(), v, server_ns, r.mutable_verdict());
      counters_->verdicts.fetch_add(1);
      Enqueue(std::move(r));
    };
    StartRead(&request_);
  }

  void OnReadDone(bool ok) override {
    if (!ok) {  // the client half-closed (or the call is gone): flush and finish
      FinishWhenDrained(grpc::Status::OK);
      return;
    }
    batch_received_ns_ = NowNs();
    absl::Status s = Handle();
    if (!s.ok()) {
      FinishWhenDrained(ToGrpcStatus(s));
      return;
    }
    std::lock_guard<std::mutex> l(mu_);
    if (static_cast<int>(queue_.size()) < host_->config().max_queued_responses) {
      StartRead(&request_);
    } else {
      read_paused_ = true;
    }
  }

  void OnWriteDone(bool ok) override {
    std::lock_guard<std::mutex> l(mu_);
    queue_.pop_front();
    counters_->queued = queue_.size();
    writing_ = false;
    if (!ok) {  // the call is cancelled or broken; nothing more will be delivered
      queue_.clear();
      broken_ = true;
    }
    if (!queue_.empty()) {
      writing_ = true;
      StartWrite(&queue_.front());
      return;
    }
    if (finishing_ && !finished_) {
      finished_ = true;
      Finish(finish_status_);
      return;
    }
    if (read_paused_ && !finishing_) {
      read_paused_ = false;
      StartRead(&request_);
    }
  }

  void OnCancel() override {}

  void OnDone() override {
    if (counters_) host_->CloseStream(counters_->id);
    delete this;
  }

 private:
  absl::Status Handle() {
    if (request_.has_state()) {
      const int st = host_->task().StateIndex(request_.state().state());
      if (st < 0) {
        return InvalidField("state.state", "'" + request_.state().state() + "'",
                            "a state of task '" + host_->task().name() + "'");
      }
      PMON_RETURN_IF_ERROR(pipeline_->SetState(st));
      counters_->state = st;
      return absl::OkStatus();
    }
    if (!request_.has_batch()) return absl::InvalidArgumentError("empty MonitorRequest");
    const v1::SensorBatch& b = request_.batch();
    const std::uint64_t index = counters_->batches.fetch_add(1);
    if (absl::Status s = ValidateBatch(b); !s.ok()) {
      return absl::InvalidArgumentError("batch " + std::to_string(index) + ": " +
                                        std::string(s.message()));
    }
    if (b.stamp_ns_size() == 0) return absl::OkStatus();
    if (b.stamp_ns(0) <= last_stamp_ns_) {
      return absl::InvalidArgumentError(
          "batch " + std::to_string(index) +
          ": sample 0: stamp_ns = " + std::to_string(b.stamp_ns(0)) +
          ". Violated constraint: greater than the previous batch's last stamp (" +
          std::to_string(last_stamp_ns_) + ")");
    }
    last_stamp_ns_ = b.stamp_ns(b.stamp_ns_size() - 1);
    BatchToSamples(b, &samples_);
    counters_->samples.fetch_add(samples_.size());
    // A newly installed fusion takes effect between batches (the pipeline reads it per window).
    if (!pipeline_->window_open()) fusion_.Refresh(host_->CurrentFusion());
    pipeline_->Push(samples_, sink_);
    counters_->state = pipeline_->state();
    counters_->gaps = pipeline_->gaps();
    counters_->missing = pipeline_->missing_samples();
    return absl::OkStatus();
  }

  void Enqueue(v1::MonitorResponse r) {
    std::lock_guard<std::mutex> l(mu_);
    if (broken_) return;
    queue_.push_back(std::move(r));
    counters_->queued = queue_.size();
    if (!writing_) {
      writing_ = true;
      StartWrite(&queue_.front());
    }
  }

  void FinishWhenDrained(grpc::Status status) {
    std::lock_guard<std::mutex> l(mu_);
    if (finishing_) return;
    finishing_ = true;
    finish_status_ = std::move(status);
    if (!writing_ && !finished_) {
      finished_ = true;
      Finish(finish_status_);
    }
  }

  MonitorHost* host_;
  std::shared_ptr<StreamCounters> counters_;
  HostFusion fusion_;  // before pipeline_, which points to it
  std::unique_ptr<Pipeline> pipeline_;
  Pipeline::Sink sink_;
  v1::MonitorRequest request_;
  std::vector<Sample> samples_;
  std::int64_t last_stamp_ns_ = std::numeric_limits<std::int64_t>::min();
  std::int64_t batch_received_ns_ = 0;

  std::mutex mu_;                          // the write queue and the flags below
  std::deque<v1::MonitorResponse> queue_;  // front is being written while writing_
  bool writing_ = false, read_paused_ = false, finishing_ = false, finished_ = false,
       broken_ = false;
  grpc::Status finish_status_;
};

// ---------------------------------------------------------------------------------------------
// The service.

class MonitorServiceImpl final
    : public v1::MonitorService::WithCallbackMethod_Monitor<v1::MonitorService::Service> {
 public:
  explicit MonitorServiceImpl(MonitorHost* host) : host_(host) {}

  grpc::Status ListPlugins(grpc::ServerContext*, const v1::ListPluginsRequest*,
                           v1::ListPluginsResponse* out) override {
    for (auto& p : host_->ListLoaded()) *out->add_loaded() = std::move(p);
    for (const auto& n : host_->Available()) out->add_available(n);
    return grpc::Status::OK;
  }

  grpc::Status LoadPlugin(grpc::ServerContext*, const v1::LoadPluginRequest* req,
                          v1::PluginStatus* out) override {
    auto s = host_->Load(req->name(), req->config_json());
    if (!s.ok()) return ToGrpcStatus(s.status());
    *out = std::move(*s);
    return grpc::Status::OK;
  }

  grpc::Status UnloadPlugin(grpc::ServerContext*, const v1::UnloadPluginRequest* req,
                            v1::UnloadPluginResponse*) override {
    return ToGrpcStatus(host_->Unload(req->name()));
  }

  grpc::Status Train(
      grpc::ServerContext* ctx,
      grpc::ServerReaderWriter<v1::TrainProgress, v1::TrainRequest>* stream) override {
    v1::TrainRequest req;
    if (!stream->Read(&req) || !req.has_start()) {
      return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT,
                          "Train: the first request must be a TrainStart");
    }
    const v1::TrainStart start = req.start();
    const bool train = !start.plugin().empty();
    const bool calibrate = !start.calibration_dataset_path().empty();
    if (!train && !calibrate && start.fusion_policy().empty()) {
      return ToGrpcStatus(InvalidField(
          "TrainStart.plugin", "''",
          "a loaded plugin (or, to calibrate only, calibration_dataset_path / fusion_policy)"));
    }
    if (train) {
      if (auto h = host_->Find(start.plugin()); !h.ok()) return ToGrpcStatus(h.status());
    }
    // Fusion fields are checked before anything is trained: a bad request changes nothing.
    if (absl::Status s = host_->CheckFusionRequest(start); !s.ok()) return ToGrpcStatus(s);
    std::optional<Dataset> calibration;
    if (calibrate) {
      auto d = ReadDataset(start.calibration_dataset_path());
      if (!d.ok()) {
        return ToGrpcStatus(absl::Status(
            d.status().code(), "calibration_dataset_path: " + std::string(d.status().message())));
      }
      calibration = std::move(*d);
    }
    auto progress = [&](v1::TrainProgress p) { stream->Write(p); };
    if (!train) {  // calibrate / switch policy only
      auto fusion =
          host_->ApplyFusion(start, calibration ? &*calibration : nullptr, false, progress);
      if (!fusion.ok()) return ToGrpcStatus(fusion.status());
      v1::TrainProgress done;
      done.set_stage("done");
      done.set_examples(calibration ? static_cast<int>(calibration->examples.size()) : 0);
      done.set_message("fusion: " + *fusion);
      done.set_fusion(*fusion);
      done.set_done(true);
      stream->Write(done);
      return grpc::Status::OK;
    }
    Dataset dataset;
    if (!start.dataset_path().empty()) {
      auto d = ReadDataset(start.dataset_path());
      if (!d.ok()) return ToGrpcStatus(d.status());
      dataset = std::move(*d);
    } else {
      dataset.header.set_sample_rate_hz(host_->config().sample_rate_hz);
      dataset.header.set_task(host_->task().name());
      for (int k = 0; k < host_->task().num_events(); ++k) {
        dataset.header.add_event_names(host_->task().event(k).name());
      }
      while (stream->Read(&req)) {
        if (!req.has_example()) {
          return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT,
                              "Train: only the first request may be a TrainStart");
        }
        if (absl::Status s = ValidateExample(req.example(), dataset.header); !s.ok()) {
          return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT,
                              "example " + std::to_string(dataset.examples.size()) + ": " +
                                  std::string(s.message()));
        }
        dataset.examples.push_back(std::move(*req.mutable_example()));
      }
    }
    if (ctx->IsCancelled()) return grpc::Status(grpc::StatusCode::CANCELLED, "cancelled");
    if (dataset.examples.empty()) {
      return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, "Train: no examples");
    }
    v1::TrainProgress received;
    received.set_stage("received");
    received.set_examples(static_cast<int>(dataset.examples.size()));
    received.set_message(std::to_string(dataset.examples.size()) + " examples");
    stream->Write(received);
    auto done = host_->Train(start.plugin(), dataset, start.save_model(), progress,
                             [ctx] { return ctx->IsCancelled(); });
    if (!done.ok()) return ToGrpcStatus(done.status());
    auto fusion = host_->ApplyFusion(start, calibration ? &*calibration : nullptr, true, progress);
    if (!fusion.ok()) {
      return ToGrpcStatus(absl::Status(fusion.status().code(),
                                       "plugin '" + start.plugin() +
                                           "' was trained and swapped in, but the fusion failed: " +
                                           std::string(fusion.status().message())));
    }
    done->set_fusion(*fusion);
    stream->Write(*done);
    return grpc::Status::OK;
  }

  grpc::Status GetModel(grpc::ServerContext*, const v1::GetModelRequest* req,
                        v1::GetModelResponse* out) override {
    auto m = host_->GetModel(req->plugin());
    if (!m.ok()) return ToGrpcStatus(m.status());
    out->set_plugin(req->plugin());
    out->set_model(std::move(*m));
    return grpc::Status::OK;
  }

  grpc::Status PutModel(grpc::ServerContext*, const v1::PutModelRequest* req,
                        v1::PluginStatus* out) override {
    auto s = host_->PutModel(req->plugin(), req->model(), req->save_model());
    if (!s.ok()) return ToGrpcStatus(s.status());
    *out = std::move(*s);
    return grpc::Status::OK;
  }

  grpc::Status Recognize(grpc::ServerContext*, const v1::RecognizeRequest* req,
                         v1::Verdict* out) override {
    const std::int64_t t0 = NowNs();
    const TaskModel& task = host_->task();
    const int state = task.StateIndex(req->state());
    if (state < 0) {
      return ToGrpcStatus(
          InvalidField("state", "'" + req->state() + "'", "a state of task '" + task.name() + "'"));
    }
    if (absl::Status s = ValidateBatch(req->window()); !s.ok()) {
      return ToGrpcStatus(absl::InvalidArgumentError("window: " + std::string(s.message())));
    }
    const int n = req->window().stamp_ns_size();
    if (req->onset_index() < 0 || req->onset_index() >= std::max(n, 1)) {
      return ToGrpcStatus(InvalidField("onset_index", req->onset_index(),
                                       "0 <= onset_index < samples (" + std::to_string(n) + ")"));
    }
    auto stage = host_->MakeStage();
    if (!stage.ok()) return ToGrpcStatus(stage.status());
    if (n - req->onset_index() < (*stage)->samples_needed()) {
      return ToGrpcStatus(InvalidField(
          "window.stamp_ns size from onset_index", n - req->onset_index(),
          ">= " + std::to_string((*stage)->samples_needed()) + " (the feature stage's window)"));
    }
    if (absl::Status s = host_->ReadyToRecognize(); !s.ok()) return ToGrpcStatus(s);
    std::vector<Sample> samples = ToSamples(req->window());
    std::vector<std::shared_ptr<GuardedMonitor>> guards;
    for (const auto& e : host_->Current()->monitors) {
      guards.push_back(std::make_shared<GuardedMonitor>(e.plugin));
    }
    std::vector<double> features(static_cast<std::size_t>((*stage)->frames()) * (*stage)->dim());
    PipelineVerdict v;
    HostFusion fusion;  // this call's own scratch
    fusion.Refresh(host_->CurrentFusion());
    RecognizeWindow(task, state, samples, req->onset_index(), host_->config().sample_rate_hz,
                    **stage, guards, fusion, features, v);
    const std::int64_t server_ns = NowNs() - t0;
    host_->Record(v, server_ns);
    ToProto(task, v, server_ns, out);
    return grpc::Status::OK;
  }

  grpc::ServerBidiReactor<v1::MonitorRequest, v1::MonitorResponse>* Monitor(
      grpc::CallbackServerContext* ctx) override {
    return new MonitorStream(host_, ctx);
  }

  grpc::Status GetStats(grpc::ServerContext*, const v1::GetStatsRequest*, v1::Stats* out) override {
    *out = host_->Stats();
    return grpc::Status::OK;
  }

 private:
  MonitorHost* host_;
};

// ---------------------------------------------------------------------------------------------

absl::StatusOr<std::unique_ptr<MonitorServer>> MonitorServer::Start(const ServerConfig& config) {
  PMON_RETURN_IF_ERROR(ValidateServerConfig(config));
  PMON_ASSIGN_OR_RETURN(TaskModel task, TaskModel::FromTextFile(config.task_file));
  DetectorConfig defaults;
  defaults.sample_rate_hz = config.sample_rate_hz;
  PMON_ASSIGN_OR_RETURN(DetectorConfig detector,
                        ParseDetectorConfig(config.detector_json, defaults));
  if (detector.sample_rate_hz != config.sample_rate_hz) {
    return InvalidField("detector.sample_rate_hz", detector.sample_rate_hz,
                        "equal to sample_rate_hz (" + std::to_string(config.sample_rate_hz) + ")");
  }
  // Check the feature stage and the detector fit together once, before serving.
  {
    PMON_ASSIGN_OR_RETURN(std::unique_ptr<FeatureStage> stage,
                          MakeFeatureStage(config.features_json, config.sample_rate_hz));
    const ProductFusion fusion;
    PMON_RETURN_IF_ERROR(Pipeline::Create(
                             &task, detector, std::move(stage),
                             [] { return std::shared_ptr<const MonitorSet>(); }, &fusion, 0)
                             .status());
  }
  auto server = std::unique_ptr<MonitorServer>(new MonitorServer());
  server->host_ = std::make_unique<MonitorHost>(config, std::move(task), detector);
  for (const auto& p : config.plugins) {
    auto s = server->host_->Load(p.name, p.config_json);
    if (!s.ok()) {
      return absl::Status(s.status().code(),
                          "--plugin " + p.name + ": " + std::string(s.status().message()));
    }
  }
  if (!config.fusion_file.empty()) {
    auto text = ReadFile(config.fusion_file);
    if (!text.ok()) {
      return absl::Status(text.status().code(),
                          "--fusion: " + std::string(text.status().message()));
    }
    auto model = FusionModel::FromJson(*text, server->host_->task());
    if (!model.ok()) {
      return absl::Status(model.status().code(), "--fusion " + config.fusion_file.string() + ": " +
                                                     std::string(model.status().message()));
    }
    const std::string policy = config.fusion_policy.empty() ? "controller" : config.fusion_policy;
    auto installed =
        server->host_->InstallFusion(std::make_shared<const FusionModel>(std::move(*model)), policy,
                                     "--fusion " + config.fusion_file.string());
    if (!installed.ok()) {
      return absl::Status(installed.status().code(), "--fusion " + config.fusion_file.string() +
                                                         " --policy " + policy + ": " +
                                                         std::string(installed.status().message()));
    }
  } else if (!config.fusion_policy.empty() && config.fusion_policy != "product") {
    return InvalidField("--policy", "'" + config.fusion_policy + "'",
                        "\"product\" unless --fusion FILE gives a calibrated model");
  }
  server->service_ = std::make_unique<MonitorServiceImpl>(server->host_.get());

  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  int port = 0;
  builder.AddListeningPort(config.listen, grpc::InsecureServerCredentials(), &port);
  builder.RegisterService(server->service_.get());
  builder.SetMaxReceiveMessageSize(config.max_message_bytes);
  builder.SetMaxSendMessageSize(config.max_message_bytes);
  builder.AddChannelArgument(GRPC_ARG_MAX_CONCURRENT_STREAMS, config.max_streams + 16);
  server->server_ = builder.BuildAndStart();
  if (!server->server_ || port == 0) {
    return absl::UnavailableError("cannot listen on " + config.listen);
  }
  server->port_ = port;
  server->address_ = config.listen.substr(0, config.listen.rfind(':')) + ":" + std::to_string(port);
  server->host_->set_health(server->server_->GetHealthCheckService());
  return server;
}

MonitorServer::~MonitorServer() { Shutdown(std::chrono::milliseconds(0)); }

std::shared_ptr<grpc::Channel> MonitorServer::InProcessChannel() {
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(host_->config().max_message_bytes);
  args.SetMaxSendMessageSize(host_->config().max_message_bytes);
  return server_->InProcessChannel(args);
}

void MonitorServer::Shutdown(std::chrono::milliseconds grace) {
  if (!server_) return;
  server_->Shutdown(std::chrono::system_clock::now() + grace);
  server_->Wait();
  server_.reset();
}

void MonitorServer::Wait() {
  if (server_) server_->Wait();
}

namespace {
std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }
}  // namespace

int RunServer(const ServerConfig& config) {
  auto server = MonitorServer::Start(config);
  if (!server.ok()) {
    std::cerr << "pmon-monitor: " << server.status() << "\n";
    return 2;
  }
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  std::cout << "listening on " << (*server)->address() << std::endl;
  while (!g_stop) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  (*server)->Shutdown();
  return 0;
}

}  // namespace pmon::monitor
