#pragma once
// The monitor server (DESIGN §7): a gRPC server (proto/pmon/v1/monitor.proto) that hosts monitor
// plugins, recognises events live on sensor streams (framework/pipeline.h), trains and keeps their
// models.
//
// Threading model. Unary calls and Train use gRPC's synchronous thread pool; Monitor streams use
// the callback API (grpc::ServerBidiReactor), so hundreds of streams need no thread each. A
// stream's pipeline runs on the gRPC thread that delivers its batch (features + Recognize are tens
// of microseconds), one batch at a time per stream. Each stream has at most one write outstanding
// and a bounded queue of responses; when its client reads too slowly the queue fills and the server
// stops reading that stream (back-pressure on it alone), so a slow client never stalls the others
// and no verdict is dropped.
//
// Models. Training builds a fresh plugin instance, trains it and swaps it in; streams keep the old
// model until their next window. Models live in <model_dir>/<plugin>.pmodel, written to a
// temporary file and renamed (atomic on POSIX), and are loaded with the plugin when present.
//
// Fusion (docs/monitor.md, docs/fusion.md). Verdicts fuse the monitors with the plain product rule
// until a calibrated fusion model (framework/fusion.h) is installed: at start from a JSON file
// (--fusion FILE --policy NAME, e.g. written by `pmon eval --fusion-out`), or by a Train call with
// a calibration dataset (TrainStart.calibration_dataset_path, fusion_policy). The model's
// monitors are mapped onto the server's (alphabetical) monitor set by name once, at install; a
// loaded plugin the model does not know, or a model monitor that is not loaded, is
// FAILED_PRECONDITION naming it, and while a model is installed LoadPlugin/UnloadPlugin calls that
// would break that match are refused the same way (switch to "product" first). Sequential policies
// (controller, fixed_order, a single monitor) run only the monitors they ask for. Each stream
// keeps its own PolicyFusion (its scratch) and picks up a newly installed model between batches.
// GetStats reports the fusion in use (Stats.fusion).
//
// Health (grpc.health.v1, service "" and "pmon.v1.MonitorService"): NOT_SERVING until at least
// one plugin is loaded and every loaded plugin is trained.
//
// Status codes: absl::Status codes map one to one onto grpc::StatusCode (ToGrpcStatus).

#include <grpcpp/grpcpp.h>

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"

namespace pmon::monitor {

struct PluginSpec {
  std::string name;
  std::string config_json = "{}";
};

struct ServerConfig {
  std::string listen = "127.0.0.1:0";  // HOST:PORT; port 0 picks a free one
  std::vector<std::filesystem::path> plugin_dirs;
  std::filesystem::path model_dir;  // empty: models are not kept on disk
  std::filesystem::path task_file = "tasks/l_shape_planar.textproto";
  std::string features_json = R"({"type":"spectral"})";  // pmon::MakeFeatureStage
  std::string detector_json = "{}";                      // pmon::ParseDetectorConfig
  double sample_rate_hz = 500.0;
  std::vector<PluginSpec> plugins;  // loaded at start, in order
  int max_streams = 1024;           // concurrent Monitor streams; more get RESOURCE_EXHAUSTED
  int max_message_bytes = 64 << 20;
  int max_queued_responses = 64;  // per stream; beyond it the server stops reading that stream
  // Calibrated fusion model (JSON, framework/fusion.h) installed at start; empty: product rule.
  std::filesystem::path fusion_file;
  std::string fusion_policy;  // policy name; "" = "controller" with a fusion_file, else "product"
  // Where Train and calibration cut their windows: "onset" (the labelled onset, as `pmon eval`)
  // or "trigger" (where this server's detector first triggers around the onset, as on line;
  // framework/dataset.h WindowPlacement).
  std::string train_windows = "onset";
  // Train only (not calibration): one more window per example at each offset (samples) from the
  // placed one — augmentation for an on-line trigger whose position varies (WindowPlacement).
  std::vector<int> train_window_offsets;
};

// Reads a JSON config file: {"listen", "plugin_dirs":[..], "model_dir", "task", "features":{..},
// "detector":{..}, "sample_rate_hz", "plugins":[{"name", "config":{..}}], "max_streams",
// "max_message_bytes", "max_queued_responses", "fusion", "policy", "train_windows",
// "train_window_offsets":[..]}. Fields absent keep `base`.
// Unknown keys and bad values are INVALID_ARGUMENT naming the key.
absl::StatusOr<ServerConfig> ReadServerConfig(const std::filesystem::path& path, ServerConfig base);
absl::Status ValidateServerConfig(const ServerConfig& config);

// absl → gRPC at the service edge: the canonical codes are the same numbers.
grpc::Status ToGrpcStatus(const absl::Status& s);

class MonitorHost;

class MonitorServer {
 public:
  // Validates the config, loads the task, the plugins and their saved models, and starts serving.
  static absl::StatusOr<std::unique_ptr<MonitorServer>> Start(const ServerConfig& config);
  ~MonitorServer();

  const std::string& address() const { return address_; }  // HOST:PORT with the bound port
  int port() const { return port_; }
  std::shared_ptr<grpc::Channel> InProcessChannel();
  // Stops accepting calls, cancels open streams after `grace`.
  void Shutdown(std::chrono::milliseconds grace = std::chrono::milliseconds(500));
  void Wait();

 private:
  MonitorServer() = default;
  std::unique_ptr<MonitorHost> host_;
  std::unique_ptr<grpc::Service> service_;
  std::unique_ptr<grpc::Server> server_;
  std::string address_;
  int port_ = 0;
};

// Starts the server, prints "listening on HOST:PORT" to stdout (flushed) once it serves, and runs
// until SIGINT or SIGTERM. Returns the process exit code.
int RunServer(const ServerConfig& config);

}  // namespace pmon::monitor
