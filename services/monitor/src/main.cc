// pmon-monitor: the monitor server. `pmon-monitor --help` lists every flag; docs/monitor.md has
// the walk-through.
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <iostream>

#include "pmon/monitor/limit_flags.h"
#include "pmon/monitor/monitor_server.h"
#include "pmon/paths/paths.h"
#include "pmon/service/serve.h"

int main(int argc, char** argv) {
  using pmon::monitor::ServerConfig;
  CLI::App app{
      "pmon-monitor: the pmon monitor server (gRPC pmon.v1.MonitorService, grpc.health.v1, "
      "server reflection). Prints 'listening on HOST:PORT' on stdout once it serves; stops on "
      "SIGINT/SIGTERM. Flags override the --config file."};
  app.set_version_flag("--version", pmon::service::VersionLine("pmon-monitor"));
  ServerConfig defaults;
  defaults.plugin_dirs = {pmon::paths::PluginDir()};
  defaults.task_file = pmon::paths::DataFile(pmon::paths::kDefaultTask);

  std::string config_file, listen, model_dir, task, features, detector, fusion, policy;
  std::vector<std::string> plugin_dirs, plugins, plugin_configs;
  double rate = 0;
  int max_streams = 0, max_message = 0, max_queued = 0;
  app.add_option("--config", config_file,
                 "JSON config file: {\"listen\", \"plugin_dirs\":[..], \"model_dir\", \"task\", "
                 "\"features\":{..}, \"detector\":{..}, \"sample_rate_hz\", "
                 "\"plugins\":[{\"name\",\"config\":{..}}], \"max_streams\", "
                 "\"max_message_bytes\", \"max_queued_responses\", \"fusion\", \"policy\"}")
      ->check(CLI::ExistingFile);
  auto* o_listen = app.add_option(
      "--listen", listen,
      "HOST:PORT to listen on; port 0 picks a free one (default " + defaults.listen + ")");
  auto* o_dirs = app.add_option("--plugin-dir", plugin_dirs,
                                "Directory searched for libpmon_<name>.so; repeatable; only these "
                                "are loaded from (default " +
                                    defaults.plugin_dirs[0].string() + ")");
  auto* o_models = app.add_option("--model-dir", model_dir,
                                  "Directory of saved models <plugin>.pmodel, loaded with each "
                                  "plugin and written atomically by Train/PutModel (default: "
                                  "none, models are not kept)");
  auto* o_task = app.add_option(
      "--task", task, "Task file, protobuf text (default " + defaults.task_file.string() + ")");
  auto* o_features =
      app.add_option("--features", features,
                     "Feature stage, JSON for pmon::MakeFeatureStage, e.g. "
                     "{\"type\":\"spectral\",\"window\":64,\"windows\":4} or "
                     "{\"type\":\"raw\",\"mode\":\"samples\",\"frames\":15} (default " +
                         defaults.features_json + ")");
  auto* o_detector = app.add_option(
      "--detector", detector,
      "Event detector, JSON: {\"delta_t_s\":0.333,\"delta_f\":9.5,\"holdoff_samples\":256,"
      "\"pretrigger_samples\":0,\"channel_x\":\"fx\",\"channel_y\":\"fy\"}; absent keys keep "
      "the paper's values");
  auto* o_rate = app.add_option("--sample-rate", rate, "Sensor rate in Hz (default 500)");
  auto* o_plugins =
      app.add_option("--plugin", plugins, "Plugin to load at start, by name; repeatable");
  auto* o_pconf = app.add_option("--plugin-config", plugin_configs,
                                 "JSON config of the --plugin at the same position; repeatable");
  auto* o_streams = app.add_option("--max-streams", max_streams,
                                   "Concurrent Monitor streams before RESOURCE_EXHAUSTED "
                                   "(default " +
                                       std::to_string(defaults.max_streams) + ")");
  auto* o_msg = app.add_option(
      "--max-message-bytes", max_message,
      "Largest request or response (default " + std::to_string(defaults.max_message_bytes) + ")");
  auto* o_queue = app.add_option("--max-queued-responses", max_queued,
                                 "Per-stream response queue; beyond it the server stops reading "
                                 "that stream (default " +
                                     std::to_string(defaults.max_queued_responses) + ")");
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
      "pmon eval; default) or trigger (where this server's detector first triggers around the "
      "onset, as on line)");
  std::vector<int> train_offsets;
  auto* o_train_offsets =
      app.add_option("--train-window-offsets", train_offsets,
                     "Train only: one more window per example at each of these offsets (samples, "
                     "comma-separated, e.g. -25,25,50) from the placed one — augmentation for an "
                     "on-line trigger whose position varies; calibration windows are not shifted")
          ->delimiter(',');
  pmon::monitor::MonitorLimits limits;
  pmon::monitor::AddLimitFlags(app, &limits);
  CLI11_PARSE(app, argc, argv);

  ServerConfig config = defaults;
  if (!config_file.empty()) {
    auto c = pmon::monitor::ReadServerConfig(config_file, defaults);
    if (!c.ok()) {
      std::cerr << "pmon-monitor: " << c.status() << "\n";
      return 2;
    }
    config = *c;
  }
  config.limits = limits;
  if (o_listen->count()) config.listen = listen;
  if (o_dirs->count()) config.plugin_dirs.assign(plugin_dirs.begin(), plugin_dirs.end());
  if (o_models->count()) config.model_dir = model_dir;
  if (o_task->count()) config.task_file = task;
  if (o_features->count()) config.features_json = features;
  if (o_detector->count()) config.detector_json = detector;
  if (o_train_windows->count()) config.train_windows = train_windows;
  if (o_train_offsets->count()) config.train_window_offsets = train_offsets;
  if (o_rate->count()) config.sample_rate_hz = rate;
  if (o_streams->count()) config.max_streams = max_streams;
  if (o_msg->count()) config.max_message_bytes = max_message;
  if (o_queue->count()) config.max_queued_responses = max_queued;
  if (o_fusion->count()) config.fusion_file = fusion;
  if (o_policy->count()) config.fusion_policy = policy;
  if (o_pconf->count() && plugin_configs.size() > plugins.size()) {
    std::cerr << "pmon-monitor: --plugin-config given " << plugin_configs.size() << " times for "
              << plugins.size() << " --plugin\n";
    return 2;
  }
  if (o_plugins->count()) {
    config.plugins.clear();
    for (std::size_t i = 0; i < plugins.size(); ++i) {
      pmon::monitor::PluginSpec s;
      s.name = plugins[i];
      if (i < plugin_configs.size()) s.config_json = plugin_configs[i];
      config.plugins.push_back(s);
    }
  }
  return pmon::monitor::RunServer(config);
}
