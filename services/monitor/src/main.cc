// pmon-monitor: the monitor server. `pmon-monitor --help` lists every flag; docs/monitor.md has
// the walk-through. Exit codes: 0 after a clean shutdown, 2 for a bad flag or configuration (the
// message names the field, the value and the rule), 1 when the server fails.
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <iostream>

#include "pmon/framework/config.h"
#include "pmon/framework/options.h"
#include "pmon/monitor/early_flags.h"
#include "pmon/monitor/limit_flags.h"
#include "pmon/monitor/monitor_server.h"
#include "pmon/paths/paths.h"
#include "pmon/service/data_dirs.h"
#include "pmon/service/security.h"
#include "pmon/service/logging.h"
#include "pmon/service/metrics.h"
#include "pmon/service/serve.h"

namespace {

constexpr int kExitUsage = 2;

int Usage(std::string_view what, const absl::Status& s) {
  std::cerr << "pmon-monitor: " << what << (what.empty() ? "" : ": ") << s.message() << "\n";
  return kExitUsage;
}

}  // namespace

int main(int argc, char** argv) {
  namespace fs = std::filesystem;
  namespace monitor = pmon::monitor;
  CLI::App app{
      "pmon-monitor: the pmon monitor server (gRPC pmon.v1.MonitorService, grpc.health.v1, "
      "server reflection). Prints 'listening on HOST:PORT' on stdout once it serves; stops on "
      "SIGINT/SIGTERM. Runs the --config configuration (default: '" +
      std::string(monitor::kDefaultConfigName) +
      "', the closed-loop demo's validated setup); flags override it."};
  app.set_version_flag("--version", pmon::service::VersionLine("pmon-monitor"));
  const std::vector<fs::path> default_dirs = {pmon::paths::PluginDir()};
  const fs::path default_task = pmon::paths::DataFile(pmon::paths::kDefaultTask);

  std::string config_file(monitor::kDefaultConfigName), listen, model_dir, task, features, detector,
      fusion, policy;
  std::vector<std::string> plugin_dirs, plugins, plugin_configs;
  double rate = 0;
  int max_streams = 0, max_message = 0, max_queued = 0;
  app.add_option(
         "--config", config_file,
         "Configuration: a name or a JSON/YAML file (config.proto pmon.v1.ServerConfig, "
         "docs/config.md; an unknown key, a wrong type or a value out of range is an error naming "
         "it). Names: 'default' = " +
             monitor::ConfigFile(monitor::kDefaultConfigName).string() +
             " (the demo's setup: hmm, qualitative and energy, detector dF 20 with 150 samples "
             "before the trigger, spectral Fx Fy Mz, training windows at the trigger with shifted "
             "copies); 'paper' = " +
             monitor::ConfigFile("paper").string() +
             " (the paper's detector dF 9.5 and features, onset windows, no plugin)")
      ->capture_default_str();
  auto* o_listen = app.add_option("--listen", listen,
                                  "HOST:PORT to listen on; port 0 picks a free one (default " +
                                      monitor::ServerConfig().listen + ")");
  auto* o_dirs = app.add_option("--plugin-dir", plugin_dirs,
                                "Directory searched for libpmon_<name>.so; repeatable; only these "
                                "are loaded from (default " +
                                    default_dirs[0].string() + ")");
  auto* o_models = app.add_option("--model-dir", model_dir,
                                  "Directory of saved models <plugin>.pmodel, loaded with each "
                                  "plugin and written atomically by Train/PutModel (default: "
                                  "none, models are not kept)");
  auto* o_task = app.add_option("--task", task,
                                "Task file, protobuf text (default " + default_task.string() + ")");
  auto* o_features = app.add_option(
      "--features", features,
      "Feature stage, JSON of config.proto FeatureConfig, e.g. "
      "{\"type\":\"spectral\",\"window\":64,\"windows\":4} or "
      "{\"type\":\"raw\",\"mode\":\"samples\",\"frames\":15}; replaces the configuration's");
  auto* o_detector = app.add_option(
      "--detector", detector,
      "Event detector, JSON of config.proto DetectorConfig, e.g. {\"delta_t_s\":0.333,"
      "\"delta_f\":9.5,\"holdoff_samples\":256,\"pretrigger_samples\":0,\"channel_x\":\"fx\","
      "\"channel_y\":\"fy\"}; replaces the configuration's, absent keys keep the paper's values");
  auto* o_rate = app.add_option("--sample-rate", rate, "Sensor rate in Hz (default 500)");
  auto* o_plugins = app.add_option("--plugin", plugins,
                                   "Plugin to load at start, by name; repeatable; replaces the "
                                   "configuration's list");
  auto* o_pconf = app.add_option("--plugin-config", plugin_configs,
                                 "Options (a JSON object) of the --plugin at the same position; "
                                 "repeatable");
  auto* o_streams = app.add_option("--max-streams", max_streams,
                                   "Concurrent Monitor streams before RESOURCE_EXHAUSTED "
                                   "(default " +
                                       std::to_string(monitor::ServerConfig().max_streams) + ")");
  auto* o_msg = app.add_option("--max-message-bytes", max_message,
                               "Largest request or response (default " +
                                   std::to_string(monitor::ServerConfig().max_message_bytes) + ")");
  auto* o_queue =
      app.add_option("--max-queued-responses", max_queued,
                     "Per-stream response queue; beyond it the server stops reading "
                     "that stream (default " +
                         std::to_string(monitor::ServerConfig().max_queued_responses) + ")");
  auto* o_fusion = app.add_option(
      "--fusion", fusion,
      "Calibrated fusion model (JSON, e.g. from `pmon eval --fusion-out` or the Calibrate RPC with "
      "save_model) to fuse the verdicts with; its monitors must be exactly the "
      "--plugin set (default: the plain product rule; the Calibrate RPC installs one at run time)");
  auto* o_policy = app.add_option(
      "--policy", policy,
      "Fusion policy with --fusion: controller (default), calibrated_product, fixed_order, "
      "majority, highest_confidence, product, or a plugin's name (that monitor alone)");
  std::string train_windows;
  auto* o_train_windows = app.add_option(
      "--train-windows", train_windows,
      "Where Train and Calibrate cut the examples' windows: onset (the labelled onset, as "
      "pmon eval) or trigger (where this server's detector first triggers around the onset, as "
      "on line)");
  std::vector<int> train_offsets;
  auto* o_train_offsets =
      app.add_option("--train-window-offsets", train_offsets,
                     "Train only: one more window per example at each of these offsets (samples, "
                     "comma-separated, e.g. -25,25,50) from the placed one — augmentation for an "
                     "on-line trigger whose position varies; calibration windows are not shifted")
          ->delimiter(',');
  pmon::service::SecurityOptions security;
  pmon::service::AddSecurityFlags(app, &security);
  pmon::service::AddDataDirFlags(app, &security.data_dirs);
  pmon::service::LoggingOptions log;
  pmon::service::MetricsOptions metrics;
  pmon::service::AddLoggingFlags(app, &log);
  pmon::service::AddQuietFlag(app, &log);
  pmon::service::AddMetricsFlags(app, &metrics);
  pmon::v1::IsolationConfig isolation_flags;  // the fields the flags give
  pmon::monitor::AddIsolationFlags(app, &isolation_flags);
  pmon::monitor::MonitorLimits limits;
  pmon::monitor::AddLimitFlags(app, &limits);
  pmon::monitor::EarlyOptions early;
  pmon::monitor::AddEarlyFlags(app, &early);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : kExitUsage;
  }
  if (auto st = pmon::service::InitLogging(log, "pmon-monitor"); !st.ok()) {
    std::cerr << "pmon-monitor: " << st << "\n";
    return kExitUsage;
  }

  const fs::path file = monitor::ConfigFile(config_file);
  auto read = monitor::ReadConfigMessage(file, default_dirs, default_task);
  if (!read.ok()) return Usage("--config " + config_file, read.status());
  pmon::v1::ServerConfig m = std::move(*read);
  if (o_listen->count()) m.set_listen(listen);
  if (o_dirs->count()) m.mutable_plugin_dirs()->Assign(plugin_dirs.begin(), plugin_dirs.end());
  if (o_models->count()) m.set_model_dir(model_dir);
  if (o_task->count()) m.set_task(task);
  if (o_features->count()) {
    if (auto s = pmon::ParseJsonMessage(features, "features", m.mutable_features()); !s.ok()) {
      return Usage("--features", s);
    }
  }
  if (o_detector->count()) {
    if (auto s = pmon::ParseJsonMessage(detector, "detector", m.mutable_detector()); !s.ok()) {
      return Usage("--detector", s);
    }
  }
  if (o_train_windows->count()) m.set_train_windows(train_windows);
  if (o_train_offsets->count()) {
    m.mutable_train_window_offsets()->Assign(train_offsets.begin(), train_offsets.end());
  }
  if (o_rate->count()) m.set_sample_rate_hz(rate);
  if (o_streams->count()) m.set_max_streams(max_streams);
  if (o_msg->count()) m.set_max_message_bytes(max_message);
  if (o_queue->count()) m.set_max_queued_responses(max_queued);
  if (o_fusion->count()) m.set_fusion(fusion);
  if (o_policy->count()) m.set_policy(policy);
  if (o_pconf->count() && plugin_configs.size() > plugins.size()) {
    std::cerr << "pmon-monitor: --plugin-config given " << plugin_configs.size() << " times for "
              << plugins.size() << " --plugin\n";
    return kExitUsage;
  }
  if (o_plugins->count()) {
    m.clear_plugins();
    for (std::size_t i = 0; i < plugins.size(); ++i) {
      auto* p = m.add_plugins();
      p->set_name(plugins[i]);
      if (i >= plugin_configs.size()) continue;
      const std::string where = "plugins[" + std::to_string(i) + "].config";
      if (auto s = pmon::ParseJsonMessage(plugin_configs[i], where, p->mutable_config()); !s.ok()) {
        return Usage("--plugin-config", s);
      }
    }
  }
  m.mutable_isolation()->MergeFrom(isolation_flags);
  if (auto s = pmon::ValidateServerConfig(m); !s.ok()) {
    return Usage("--config " + config_file + " with the flags", s);
  }
  monitor::ServerConfig config = monitor::FromMessage(m);
  config.limits = limits;        // flags only (limit_flags.h)
  config.early = early;          // flags only (early_flags.h)
  if (auto s = monitor::ValidateServerConfig(config); !s.ok()) {
    return Usage("--config " + config_file + " with the flags", s);
  }
  return monitor::RunServer(config, security, metrics);
}
