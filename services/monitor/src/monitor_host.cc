// MonitorHost: the registry, the model store, training, counters and health. The fusion half is
// in host_fusion.cc.
#include "pmon/monitor/monitor_host.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <iterator>

#include "pmon/framework/atomic_file.h"
#include "pmon/framework/options.h"
#include "pmon/framework/status.h"
#include "pmon/service/logging.h"
#include "pmon/service/metrics.h"

namespace pmon::monitor {
namespace fs = std::filesystem;
using service::Log;
using service::LogLevel;

namespace {

// Recent server-side latencies kept for Stats' percentiles.
constexpr std::size_t kLatencyWindow = 8192;

absl::StatusOr<std::string> ReadFile(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError("cannot open " + path.string());
  return std::string(std::istreambuf_iterator<char>(in), {});
}

}  // namespace

std::int64_t SteadyNowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

MonitorHost::MonitorHost(ServerConfig config, TaskModel task, DetectorConfig detector)
    : config_(std::move(config)),
      task_(std::move(task)),
      detector_(detector),
      loader_(config_.plugin_dirs),
      set_(std::make_shared<MonitorSet>()),
      latency_histogram_(service::LatencyBucketsSeconds()),
      started_ns_(SteadyNowNs()) {
  auto f = std::make_shared<InstalledFusion>();
  f->message = "the plain product rule (no calibrated fusion model installed)";
  fusion_ = std::move(f);
}

absl::StatusOr<Dataset> MonitorHost::ReadClientDataset(std::string_view field,
                                                       const std::string& name) const {
  PMON_ASSIGN_OR_RETURN(std::unique_ptr<std::istream> in, data_dirs_.Open(field, name));
  absl::StatusOr<Dataset> d = ReadDataset(*in, name);
  if (!d.ok()) {
    return absl::Status(d.status().code(),
                        std::string(field) + ": " + std::string(d.status().message()));
  }
  return d;
}

void MonitorHost::set_on_health(std::function<void(bool)> on_health) {
  on_health_ = std::move(on_health);
  UpdateHealth();
}

absl::StatusOr<std::unique_ptr<FeatureStage>> MonitorHost::MakeStage() const {
  return monitor::MakeStage(config_);
}

std::shared_ptr<const MonitorSet> MonitorHost::Current() const {
  std::lock_guard<std::mutex> l(mu_);
  return set_;
}

std::shared_ptr<const InstalledFusion> MonitorHost::CurrentFusion() const {
  std::lock_guard<std::mutex> l(mu_);
  return fusion_;
}

absl::Status MonitorHost::ReadyToRecognize() const {
  std::lock_guard<std::mutex> l(mu_);
  if (plugins_.empty()) return absl::FailedPreconditionError("no plugin loaded");
  for (const auto& [name, h] : plugins_) {
    if (!GuardedMonitor(h->plugin).trained()) {
      return absl::FailedPreconditionError("plugin '" + name + "' has no trained model");
    }
  }
  return absl::OkStatus();
}

fs::path MonitorHost::ModelPath(const std::string& name) const {
  return config_.model_dir.empty() ? fs::path() : config_.model_dir / (name + ".pmodel");
}

absl::StatusOr<WindowSet> MonitorHost::Windows(const Dataset& dataset, FeatureStage& stage,
                                               bool training) const {
  WindowPlacement placement;
  if (config_.train_windows == "trigger") placement.detector = &detector_;
  if (training) placement.extra_offsets = config_.train_window_offsets;
  return BuildWindows(dataset, task_, stage, detector_.pretrigger_samples, placement);
}

absl::Status MonitorHost::CheckRate(const Dataset& dataset, std::string_view what) const {
  if (std::abs(dataset.header.sample_rate_hz() - config_.sample_rate_hz) >
      1e-9 * config_.sample_rate_hz) {
    return absl::FailedPreconditionError(
        std::string(what) + " sample_rate_hz = " + std::to_string(dataset.header.sample_rate_hz()) +
        " but the server runs at " + std::to_string(config_.sample_rate_hz) + " Hz");
  }
  return absl::OkStatus();
}

absl::StatusOr<std::shared_ptr<HostedPlugin>> MonitorHost::Find(const std::string& name) const {
  std::lock_guard<std::mutex> l(mu_);
  auto it = plugins_.find(name);
  if (it == plugins_.end()) return absl::NotFoundError("plugin '" + name + "' is not loaded");
  return it->second;
}

absl::Status MonitorHost::CheckLoaded(const std::string& name) const {
  return Find(name).status();
}

absl::StatusOr<PluginReport> MonitorHost::Load(const std::string& name,
                                               const google::protobuf::Struct& config) {
  PMON_RETURN_IF_ERROR(ValidPluginName(name));
  std::lock_guard<std::mutex> admin(admin_mu_);
  {
    std::lock_guard<std::mutex> l(mu_);
    if (plugins_.count(name)) {
      return absl::AlreadyExistsError("plugin '" + name + "' is already loaded");
    }
    if (const auto& m = fusion_->model;
        m && std::find(m->monitors().begin(), m->monitors().end(), name) == m->monitors().end()) {
      std::string list;
      for (const auto& n : m->monitors()) list += (list.empty() ? "" : ", ") + n;
      return absl::FailedPreconditionError(
          "plugin '" + name + "' is not a monitor of the installed fusion model (policy " +
          fusion_->Policy() + ", monitors [" + list +
          "]): switch to the product rule first (Calibrate with policy \"product\"), then load "
          "it and calibrate again");
    }
  }
  PMON_ASSIGN_OR_RETURN(LoadedPlugin lp, LoadPluginInstance(loader_, name, config_.isolation));
  auto h = std::make_shared<HostedPlugin>();
  h->name = name;
  h->config = config;
  h->path = lp.path;
  h->info = lp.info;
  GuardedMonitor g(lp.plugin);
  PMON_RETURN_IF_ERROR(ConfigurePlugin(g, config, task_));
  const fs::path model = ModelPath(name);
  if (!model.empty() && fs::exists(model)) {
    absl::StatusOr<std::string> blob = ReadFile(model);
    absl::Status s = blob.ok() ? g.LoadModel(*blob) : blob.status();
    if (!s.ok()) {
      h->last_fault = "saved model " + model.string() + " not loaded: " + std::string(s.message());
      Log(LogLevel::kWarn, "model_not_loaded",
          {{"plugin", name}, {"path", model.string()}, {"error", s.message()}});
    }
  }
  h->plugin = lp.plugin;
  {
    std::lock_guard<std::mutex> l(mu_);
    plugins_[name] = h;
    RebuildSetLocked();
  }
  UpdateHealth();
  PluginReport report = Report(*h);
  Log(LogLevel::kInfo, "plugin_loaded",
      {{"plugin", name},
       {"version", report.version},
       {"path", report.path.string()},
       {"trained", report.trained},
       {"model", report.model_path.string()},
       {"isolation", IsolationModeName(config_.isolation.mode)}});
  return report;
}

absl::Status MonitorHost::Unload(const std::string& name) {
  std::lock_guard<std::mutex> admin(admin_mu_);
  {
    std::lock_guard<std::mutex> l(mu_);
    if (!plugins_.count(name)) return absl::NotFoundError("plugin '" + name + "' is not loaded");
    if (const auto& m = fusion_->model;
        m && std::find(m->monitors().begin(), m->monitors().end(), name) != m->monitors().end()) {
      std::string list;
      for (const auto& n : m->monitors()) list += (list.empty() ? "" : ", ") + n;
      return absl::FailedPreconditionError(
          "plugin '" + name + "' is a monitor of the installed fusion model (policy " +
          fusion_->Policy() + ", monitors [" + list +
          "]): switch to the product rule first (Calibrate with policy \"product\")");
    }
    plugins_.erase(name);
    RebuildSetLocked();
  }
  UpdateHealth();
  Log(LogLevel::kInfo, "plugin_unloaded", {{"plugin", name}});
  return absl::OkStatus();
}

absl::StatusOr<TrainStep> MonitorHost::Train(const std::string& name, const Dataset& dataset,
                                             bool save, const TrainProgressFn& progress,
                                             const std::function<bool()>& cancelled) {
  const std::int64_t t0 = SteadyNowNs();
  Log(LogLevel::kInfo, "training_start", {{"plugin", name}, {"examples", dataset.examples.size()}});
  absl::StatusOr<TrainStep> done = TrainOnce(name, dataset, save, progress, cancelled);
  const double seconds = static_cast<double>(SteadyNowNs() - t0) * 1e-9;
  {
    std::lock_guard<std::mutex> l(mu_);
    TrainingReport& t = trainings_[name];
    t.plugin = name;
    ++(done.ok() ? t.ok : t.failed);
    t.last_seconds = seconds;
  }
  if (done.ok()) {
    Log(LogLevel::kInfo, "training_done",
        {{"plugin", name},
         {"windows", done->examples},
         {"seconds", seconds},
         {"plugin_seconds", done->seconds},
         {"model", done->model_path.string()},
         {"summary", done->message}});
  } else {
    Log(LogLevel::kWarn, "training_failed",
        {{"plugin", name},
         {"seconds", seconds},
         {"code", absl::StatusCodeToString(done.status().code())},
         {"error", done.status().message()}});
  }
  return done;
}

absl::StatusOr<TrainStep> MonitorHost::TrainOnce(const std::string& name, const Dataset& dataset,
                                                 bool save, const TrainProgressFn& progress,
                                                 const std::function<bool()>& cancelled) {
  std::lock_guard<std::mutex> admin(admin_mu_);
  PMON_ASSIGN_OR_RETURN(std::shared_ptr<HostedPlugin> h, Find(name));
  PMON_RETURN_IF_ERROR(CheckRate(dataset, "dataset"));
  PMON_ASSIGN_OR_RETURN(std::unique_ptr<FeatureStage> stage, MakeStage());
  PMON_ASSIGN_OR_RETURN(WindowSet windows, Windows(dataset, *stage, /*training=*/true));
  const int n = static_cast<int>(windows.windows.size());
  TrainStep p;
  p.stage = "windows";
  p.examples = n;
  p.message = std::to_string(n) + " windows, features " + stage->name() + " " +
              std::to_string(stage->frames()) + "x" + std::to_string(stage->dim());
  progress(p);
  if (cancelled()) return absl::CancelledError("training cancelled by the client");
  PMON_ASSIGN_OR_RETURN(LoadedPlugin lp, LoadPluginInstance(loader_, name, config_.isolation));
  GuardedMonitor g(lp.plugin);
  PMON_RETURN_IF_ERROR(ConfigurePlugin(g, h->config, task_));
  p.stage = "training";
  p.message = "training " + name + " on " + std::to_string(n) + " examples";
  progress(p);
  PMON_ASSIGN_OR_RETURN(TrainReport report, g.Train(TrainingSet{windows.windows}));
  if (!g.trained()) {
    return absl::InternalError("plugin '" + name + "' reports untrained after Train");
  }
  if (cancelled()) return absl::CancelledError("training cancelled by the client");
  TrainStep done;
  done.examples = n;
  done.seconds = report.seconds;
  done.models = report.models;
  if (save) {
    PMON_ASSIGN_OR_RETURN(std::string blob, g.SaveModel());
    PMON_RETURN_IF_ERROR(SaveModelFile(name, blob));
    done.model_path = ModelPath(name);
  }
  {
    std::lock_guard<std::mutex> l(mu_);
    h->plugin = lp.plugin;
    h->last_fault.clear();
    RebuildSetLocked();
    done.fusion = NoteRetrainedLocked(name);
  }
  UpdateHealth();
  done.stage = "done";
  done.message = report.summary;
  done.done = true;
  return done;
}

absl::Status MonitorHost::SaveModelFile(const std::string& name, std::string_view blob) {
  if (config_.model_dir.empty()) {
    return absl::FailedPreconditionError("no model directory configured (--model-dir)");
  }
  std::error_code ec;
  fs::create_directories(config_.model_dir, ec);
  return WriteFileAtomically(ModelPath(name), blob);
}

absl::StatusOr<std::string> MonitorHost::GetModel(const std::string& name) const {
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

absl::StatusOr<PluginReport> MonitorHost::PutModel(const std::string& name, std::string_view blob,
                                                   bool save) {
  std::lock_guard<std::mutex> admin(admin_mu_);
  PMON_ASSIGN_OR_RETURN(std::shared_ptr<HostedPlugin> h, Find(name));
  PMON_ASSIGN_OR_RETURN(LoadedPlugin lp, LoadPluginInstance(loader_, name, config_.isolation));
  GuardedMonitor g(lp.plugin);
  PMON_RETURN_IF_ERROR(ConfigurePlugin(g, h->config, task_));
  PMON_RETURN_IF_ERROR(g.LoadModel(blob));
  if (save) PMON_RETURN_IF_ERROR(SaveModelFile(name, blob));
  {
    std::lock_guard<std::mutex> l(mu_);
    h->plugin = lp.plugin;
    h->last_fault.clear();
    RebuildSetLocked();
  }
  UpdateHealth();
  return Report(*h);
}

PluginReport MonitorHost::Report(const HostedPlugin& h) const {
  PluginReport r;
  r.name = h.name;
  r.version = h.info.version;
  r.description = h.info.description;
  r.needs = h.info.needs;
  r.needs_training = h.info.needs_training;
  r.config = h.config;
  r.path = h.path;
  const fs::path model = ModelPath(h.name);
  if (!model.empty() && fs::exists(model)) r.model_path = model;
  r.recognitions = h.recognitions.load();
  r.faults = h.faults.load();
  std::shared_ptr<MonitorPlugin> plugin;
  {
    std::lock_guard<std::mutex> l(mu_);
    plugin = h.plugin;
    r.last_fault = h.last_fault;
  }
  r.trained = GuardedMonitor(plugin).trained();
  r.isolation = plugin ? Isolation(*plugin) : std::nullopt;
  if (const auto& iso = r.isolation; iso && !iso->last_fault.empty()) {
    r.last_fault = iso->last_fault + " (" + (iso->up ? "up" : "down") + ", restarts " +
                   std::to_string(iso->restarts) + ", last back after " +
                   std::to_string(static_cast<int>(iso->last_recovery_ms)) + " ms)";
  }
  return r;
}

std::vector<PluginReport> MonitorHost::ListLoaded() const {
  std::vector<std::shared_ptr<HostedPlugin>> all;
  {
    std::lock_guard<std::mutex> l(mu_);
    for (const auto& [n, h] : plugins_) all.push_back(h);
  }
  std::vector<PluginReport> out;
  for (const auto& h : all) out.push_back(Report(*h));
  return out;
}

std::vector<std::string> MonitorHost::Available() const { return loader_.Available(); }

void MonitorHost::Record(const PipelineVerdict& v, std::int64_t server_ns,
                         std::span<const Sample> window, std::uint64_t stream) {
  verdicts_total_.fetch_add(1);
  if (v.event < 0) verdicts_without_event_.fetch_add(1);
  latency_histogram_.Observe(static_cast<double>(server_ns) * 1e-9);
  trail_.Add(v, server_ns, window, stream);
  std::lock_guard<std::mutex> l(mu_);
  for (const auto& m : v.monitors) {
    auto it = plugins_.find(m.name);
    if (it == plugins_.end()) continue;
    it->second->recognitions.fetch_add(1);
    if (m.faulted || m.code == RecognizeCode::kInternal || Unreachable(m.code)) {
      it->second->faults.fetch_add(1);
      it->second->last_fault = m.fault.empty() ? RecognizeCodeName(m.code) : m.fault;
      Log(LogLevel::kWarn, "plugin_fault",
          {{"plugin", m.name},
           {"code", RecognizeCodeName(m.code)},
           {"faulted", m.faulted},
           {"stream", stream},
           {"event_id", v.event_id},
           {"fault", it->second->last_fault}});
    }
  }
  if (latencies_.size() < kLatencyWindow) {
    latencies_.push_back(server_ns);
  } else {
    latencies_[latency_next_++ % kLatencyWindow] = server_ns;
  }
}

std::shared_ptr<StreamCounters> MonitorHost::OpenStream(const std::string& peer) {
  std::lock_guard<std::mutex> l(streams_mu_);
  if (static_cast<int>(streams_.size()) >= config_.max_streams) {
    ++streams_rejected_;
    Log(LogLevel::kWarn, "monitor_stream_rejected",
        {{"peer", peer}, {"max_streams", config_.max_streams}});
    return nullptr;
  }
  auto c = std::make_shared<StreamCounters>();
  c->id = ++streams_total_;
  c->peer = peer;
  streams_[c->id] = c;
  return c;
}

void MonitorHost::CloseStream(std::uint64_t id) {
  std::shared_ptr<StreamCounters> c;
  {
    std::lock_guard<std::mutex> l(streams_mu_);
    auto it = streams_.find(id);
    if (it == streams_.end()) return;
    c = it->second;
    streams_.erase(it);
  }
  Log(LogLevel::kInfo, "monitor_stream_end",
      {{"stream", id},
       {"peer", c->peer},
       {"batches", c->batches.load()},
       {"samples", c->samples.load()},
       {"events", c->events.load()},
       {"verdicts", c->verdicts.load()},
       {"gaps", c->gaps.load()},
       {"missing", c->missing.load()},
       {"state", task_.state(c->state.load()).name()}});
}

HostStats MonitorHost::Stats() const {
  HostStats s;
  s.uptime_s = static_cast<double>(SteadyNowNs() - started_ns_) * 1e-9;
  s.task = task_.name();
  s.feature_stage = MessageToJson(config_.features);
  {
    std::lock_guard<std::mutex> l(streams_mu_);
    s.streams_active = streams_.size();
    s.streams_total = streams_total_;
    s.streams_rejected = streams_rejected_;
    for (const auto& [id, c] : streams_) {
      StreamReport r;
      r.id = id;
      r.peer = c->peer;
      r.state = c->state.load();
      r.batches = c->batches;
      r.samples = c->samples;
      r.events = c->events;
      r.verdicts = c->verdicts;
      r.gaps = c->gaps;
      r.missing = c->missing;
      r.queued = c->queued;
      r.unknown = c->unknown;
      r.worst_novelty = c->worst_novelty;
      r.motion_starts = c->motion_starts;
      s.streams.push_back(std::move(r));
    }
  }
  s.fusion = Fusion();
  s.verdicts_total = verdicts_total_.load();
  s.verdicts_without_event = verdicts_without_event_.load();
  s.serving = serving_.load() == 1;
  s.events_total = events_total_.load();
  s.plugins = ListLoaded();
  std::vector<std::int64_t> lat;
  {
    std::lock_guard<std::mutex> l(mu_);
    lat = latencies_;
    for (const auto& [n, t] : trainings_) s.trainings.push_back(t);
  }
  if (!lat.empty()) {
    std::sort(lat.begin(), lat.end());
    auto q = [&](double f) {
      return static_cast<double>(
                 lat[std::min(lat.size() - 1, static_cast<std::size_t>(f * lat.size()))]) *
             1e-3;
    };
    s.latency = LatencyReport{lat.size(), q(0.5), q(0.99), static_cast<double>(lat.back()) * 1e-3};
  }
  return s;
}

void MonitorHost::RebuildSetLocked() {
  auto s = std::make_shared<MonitorSet>();
  for (const auto& [n, h] : plugins_) s->monitors.push_back({n, h->plugin, PrefixScorersLocked(*h)});
  set_ = std::move(s);
}

std::vector<std::string> MonitorHost::NamesLocked() const {
  std::vector<std::string> names;
  for (const auto& [n, h] : plugins_) names.push_back(n);
  return names;
}

void MonitorHost::UpdateHealth() {
  const absl::Status ready = ReadyToRecognize();
  if (serving_.exchange(ready.ok() ? 1 : 0) != (ready.ok() ? 1 : 0)) {
    Log(LogLevel::kInfo, "health", {{"serving", ready.ok()}, {"reason", ready.message()}});
  }
  if (on_health_) on_health_(ready.ok());
}

}  // namespace pmon::monitor
