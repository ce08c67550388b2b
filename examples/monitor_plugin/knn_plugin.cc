// An example monitor plugin, built out of tree against the installed pmon SDK: k-nearest
// neighbours over the host's features (EventWindow::features), each dimension standardised by
// the training set's spread. An event's log score is −d²/2 averaged over its k nearest training
// windows; the confidence follows from the scores (eq. 18 of Hovland & McCarragher).
//
// Config: the message pmon.knn.v1.KnnOptions (knn_options.proto), e.g. {"k": 3}; parsed by the
// SDK's ParseOptions against the one-row rule table below (an unknown key or a wrong type is
// rejected with its name). The host enforces the call order (Recognize only once trained), so the
// plugin does not re-check it.
// Threading: Recognize is const and only reads the model, so concurrent calls are safe.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "knn_options.pb.h"
#include "pmon/framework/model_blob.h"
#include "pmon/framework/options.h"
#include "pmon/framework/plugin_export.h"
#include "pmon/framework/plugin_helpers.h"
#include "pmon/framework/status.h"

namespace {

// Spread below which a dimension counts as constant and is not scaled (features are O(1)).
constexpr double kMinSpread = 1e-9;
constexpr int kMaxK = 64;

class KnnMonitor final : public pmon::MonitorPlugin {
 public:
  pmon::PluginInfo Info() const override {
    return {"knn", "1.0.0", "k nearest neighbours of the features (out-of-tree SDK example)",
            pmon::kNeedsFeatures, true};
  }

  absl::Status Configure(std::string_view json, const pmon::TaskModel& task) override {
    static const pmon::OptionTable rules = {PMON_OPTION_IN(k, 1, kMaxK)};
    PMON_ASSIGN_OR_RETURN(auto o,
                          pmon::ParseOptions<pmon::knn::v1::KnnOptions>(json, "knn", rules));
    k_ = o.k();
    examples_.clear();
    dim_ = 0;
    return absl::OkStatus();
  }

  absl::StatusOr<pmon::TrainReport> Train(const pmon::TrainingSet& set) override {
    const auto t0 = std::chrono::steady_clock::now();
    if (set.examples.empty()) return absl::InvalidArgumentError("knn: no training examples");
    const auto& f0 = set.examples[0].window.features;
    const int dim = f0.frames * f0.dim;
    std::vector<double> mean(dim, 0.0), var(dim, 0.0);
    std::map<int, std::vector<std::vector<double>>> by_event;
    for (std::size_t i = 0; i < set.examples.size(); ++i) {
      const auto& f = set.examples[i].window.features;
      if (f.frames * f.dim != dim) {
        return pmon::InvalidField("examples[" + std::to_string(i) + "].features size",
                                  f.frames * f.dim, "the same for every example");
      }
      by_event[set.examples[i].event].emplace_back(f.data, f.data + dim);
      for (int d = 0; d < dim; ++d) mean[d] += f.data[d];
    }
    const double n = static_cast<double>(set.examples.size());
    for (double& m : mean) m /= n;
    for (const auto& [e, rows] : by_event) {
      for (const auto& r : rows) {
        for (int d = 0; d < dim; ++d) var[d] += (r[d] - mean[d]) * (r[d] - mean[d]);
      }
    }
    scale_.assign(dim, 1.0);
    for (int d = 0; d < dim; ++d) {
      const double sd = std::sqrt(var[d] / n);
      if (sd > kMinSpread) scale_[d] = 1.0 / sd;
    }
    dim_ = dim;
    examples_ = std::move(by_event);
    pmon::TrainReport r;
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    r.summary = std::to_string(set.examples.size()) + " windows of " +
                std::to_string(examples_.size()) + " events kept, k = " + std::to_string(k_);
    return r;
  }

  bool trained() const override { return dim_ > 0; }

  pmon::RecognizeCode Recognize(const pmon::EventWindow& w, std::span<const int> admissible,
                                pmon::Recognition& out) const override {
    const auto t0 = std::chrono::steady_clock::now();
    if (out.log_scores.size() < admissible.size() || w.features.data == nullptr ||
        w.features.frames * w.features.dim != dim_)
      return pmon::RecognizeCode::kBadInput;
    double nearest[kMaxK];
    for (std::size_t i = 0; i < admissible.size(); ++i) {
      auto it = examples_.find(admissible[i]);
      if (it == examples_.end()) {
        out.log_scores[i] = -std::numeric_limits<double>::infinity();
        continue;
      }
      const int k = std::min<int>(k_, static_cast<int>(it->second.size()));
      std::fill(nearest, nearest + k, std::numeric_limits<double>::infinity());
      for (const auto& r : it->second) {
        double d2 = 0;
        for (int d = 0; d < dim_; ++d) {
          const double e = (w.features.data[d] - r[d]) * scale_[d];
          d2 += e * e;
        }
        // Keep the k smallest (k is small: insertion into a sorted array).
        if (d2 < nearest[k - 1]) {
          int j = k - 1;
          while (j > 0 && nearest[j - 1] > d2) {
            nearest[j] = nearest[j - 1];
            --j;
          }
          nearest[j] = d2;
        }
      }
      double sum = 0;
      for (int j = 0; j < k; ++j) sum += nearest[j];
      out.log_scores[i] = -0.5 * sum / k;
    }
    return pmon::FinishRecognition(admissible, t0, out);
  }

  absl::StatusOr<std::string> SaveModel() const override {
    nlohmann::json j;
    j["k"] = k_;
    j["scale"] = scale_;
    for (const auto& [e, rows] : examples_) j["examples"][std::to_string(e)] = rows;
    return pmon::WrapModelBlob("knn", 1, j.dump());
  }

  absl::Status LoadModel(std::string_view bytes) override {
    PMON_ASSIGN_OR_RETURN(std::string_view payload, pmon::UnwrapModelBlob(bytes, "knn", 1));
    auto j = nlohmann::json::parse(payload, nullptr, false);
    if (j.is_discarded() || !j.contains("scale") || !j.contains("examples")) {
      return absl::DataLossError("knn model: bad payload");
    }
    std::map<int, std::vector<std::vector<double>>> ex;
    for (auto& [e, rows] : j["examples"].items()) {
      ex[std::stoi(e)] = rows.get<std::vector<std::vector<double>>>();
    }
    scale_ = j["scale"].get<std::vector<double>>();
    examples_ = std::move(ex);
    dim_ = static_cast<int>(scale_.size());
    return absl::OkStatus();
  }

 private:
  int k_ = 1;
  int dim_ = 0;
  std::vector<double> scale_;
  std::map<int, std::vector<std::vector<double>>> examples_;
};

std::unique_ptr<pmon::MonitorPlugin> CreateKnn() { return std::make_unique<KnnMonitor>(); }

}  // namespace

PMON_EXPORT_MONITOR(CreateKnn)
