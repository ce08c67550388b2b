// A minimal real monitor for the loader's tests: nearest centroid of the host's features.
// Config: pmon.centroid.v1.CentroidOptions {"throw_in_recognize": bool, "throw_in_configure":
// bool}.
#include <chrono>
#include <cstring>
#include <map>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "centroid_options.pb.h"
#include "pmon/framework/model_blob.h"
#include "pmon/framework/options.h"
#include "pmon/framework/plugin_export.h"
#include "pmon/framework/plugin_helpers.h"
#include "pmon/framework/status.h"

namespace {

class CentroidMonitor final : public pmon::MonitorPlugin {
 public:
  pmon::PluginInfo Info() const override {
    return {"centroid", "1.0.0", "nearest centroid of the features (test plugin)",
            pmon::kNeedsFeatures, true};
  }

  absl::Status Configure(std::string_view json, const pmon::TaskModel& task) override {
    PMON_ASSIGN_OR_RETURN(
        auto o, pmon::ParseOptions<pmon::centroid::v1::CentroidOptions>(json, "centroid"));
    throw_in_recognize_ = o.throw_in_recognize();
    if (o.throw_in_configure()) throw std::runtime_error("configure exploded");
    num_events_ = task.num_events();
    centroids_.clear();
    return absl::OkStatus();
  }

  absl::StatusOr<pmon::TrainReport> Train(const pmon::TrainingSet& set) override {
    std::map<int, std::pair<std::vector<double>, int>> acc;
    for (const auto& ex : set.examples) {
      const auto& f = ex.window.features;
      auto& [sum, n] = acc[ex.event];
      sum.resize(static_cast<std::size_t>(f.frames) * f.dim, 0.0);
      for (int i = 0; i < f.frames * f.dim; ++i) sum[i] += f.data[i];
      ++n;
    }
    centroids_.clear();
    for (auto& [e, sn] : acc) {
      for (double& v : sn.first) v /= sn.second;
      centroids_[e] = sn.first;
    }
    pmon::TrainReport r;
    r.summary = std::to_string(centroids_.size()) + " centroids";
    return r;
  }

  bool trained() const override { return !centroids_.empty(); }

  pmon::RecognizeCode Recognize(const pmon::EventWindow& w, std::span<const int> admissible,
                                pmon::Recognition& out) const override {
    if (throw_in_recognize_) throw std::runtime_error("recognize exploded");
    const auto t0 = std::chrono::steady_clock::now();
    if (out.log_scores.size() < admissible.size()) return pmon::RecognizeCode::kBadInput;
    for (std::size_t i = 0; i < admissible.size(); ++i) {
      auto it = centroids_.find(admissible[i]);
      if (it == centroids_.end()) {
        out.log_scores[i] = -std::numeric_limits<double>::infinity();
        continue;
      }
      if (it->second.size() != static_cast<std::size_t>(w.features.frames * w.features.dim)) {
        return pmon::RecognizeCode::kBadInput;
      }
      double d2 = 0;
      for (std::size_t k = 0; k < it->second.size(); ++k) {
        d2 += (w.features.data[k] - it->second[k]) * (w.features.data[k] - it->second[k]);
      }
      out.log_scores[i] = -0.5 * d2;
    }
    return pmon::FinishRecognition(admissible, t0, out);
  }

  absl::StatusOr<std::string> SaveModel() const override {
    nlohmann::json j;
    for (const auto& [e, c] : centroids_) j[std::to_string(e)] = c;
    return pmon::WrapModelBlob("centroid", 1, j.dump());
  }

  absl::Status LoadModel(std::string_view bytes) override {
    PMON_ASSIGN_OR_RETURN(std::string_view payload, pmon::UnwrapModelBlob(bytes, "centroid", 1));
    auto j = nlohmann::json::parse(payload, nullptr, false);
    if (j.is_discarded()) return absl::DataLossError("centroid model: bad JSON");
    std::map<int, std::vector<double>> c;
    for (auto& [k, v] : j.items()) c[std::stoi(k)] = v.get<std::vector<double>>();
    centroids_ = std::move(c);
    return absl::OkStatus();
  }

 private:
  bool throw_in_recognize_ = false;
  int num_events_ = 0;
  std::map<int, std::vector<double>> centroids_;
};

std::unique_ptr<pmon::MonitorPlugin> CreateCentroid() { return std::make_unique<CentroidMonitor>(); }

}  // namespace

PMON_EXPORT_MONITOR(CreateCentroid)
