// The "hmm" monitor: one Gaussian HMM per task event (Hovland & McCarragher §3), trained by
// Baum–Welch on the host's feature sequences (EventWindow::features, T × D row-major), and
// recognition by the forward score of each admissible event's model (docs/hmm.md).
//
// Configuration: the message pmon.hmm.v1.HmmOptions (hmm_options.proto, every field optional), e.g.
//   {"states":7, "topology":"paper"|"left_to_right"|"ergodic",
//    "covariance":"full"|"diagonal"|"shrinkage"|"floor", "shrinkage":0.3, "prior_frames":30,
//    "covariance_floor":1e-3, "max_iterations":100, "tolerance":1e-4,
//    "init":"paper"|"segments", "threads":0, "anytime_frames":0, "terminal":"paper"|"none"}
// parsed with the SDK's ParseOptions against the rule table HmmRules (unknown keys and wrong
// types are rejected with the field's name).
// "covariance": full = plain maximum likelihood (singular with the paper's 20 examples);
// floor = ML + covariance_floor·I; diagonal = diagonal ML + floor; shrinkage (the default,
// chosen by measurement, docs/hmm.md) = full covariance, MAP toward the pooled covariance with
// prior_frames pseudo-frames, then pulled toward its diagonal by `shrinkage`, then the floor.
// Events without training examples get no model and score −inf.
//
// Recognize is allocation-free and thread-safe: CompiledHmm::ScoreFrames keeps its scratch on the
// stack, and the models are read-only once trained or loaded.
#include <chrono>
#include <cmath>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>

#include "hmm_options.pb.h"
#include "pmon/framework/model_blob.h"
#include "pmon/framework/options.h"
#include "pmon/framework/plugin_export.h"
#include "pmon/framework/plugin_helpers.h"
#include "pmon/framework/status.h"
#include "pmon/hmm/baum_welch.h"
#include "pmon/hmm/init.h"
#include "pmon/hmm/model_io.h"

namespace pmon::hmm {
namespace {

using Json = nlohmann::json;

constexpr std::uint32_t kPayloadVersion = 1;
constexpr char kKind[] = "hmm";
constexpr int kMaxConfigStates = kMaxStates;

using HmmConfig = v1::HmmOptions;

// The range rules of HmmOptions, one row each (options.h); the rules across fields follow in
// ParseConfig.
const OptionTable& HmmRules() {
  static const OptionTable t = {
      PMON_OPTION_IN(states, 1, kMaxConfigStates),
      PMON_OPTION_IN(shrinkage, 0, 1),
      PMON_OPTION_GE(prior_frames, 0),
      PMON_OPTION_GE(covariance_floor, 0),
      PMON_OPTION_GE(max_iterations, 1),
      PMON_OPTION_GE(tolerance, 0),
      PMON_OPTION_IN(threads, 0, 256),
      PMON_OPTION_GE(anytime_frames, 0),
  };
  return t;
}

TrainOptions Options(const HmmConfig& c) {
  TrainOptions o;
  o.covariance = c.covariance() == "diagonal" ? CovarianceKind::kDiagonal : CovarianceKind::kFull;
  o.shrinkage = c.covariance() == "shrinkage" ? c.shrinkage() : 0.0;
  o.prior_frames = c.covariance() == "shrinkage" ? c.prior_frames() : 0.0;
  o.covariance_floor = c.covariance() == "full" ? 0.0 : c.covariance_floor();
  o.max_iterations = c.max_iterations();
  o.tolerance = c.tolerance();
  o.threads = c.threads();
  return o;
}

absl::Status OneOf(const char* field, const std::string& v,
                   std::initializer_list<const char*> allowed) {
  std::string list;
  for (const char* a : allowed) {
    if (v == a) return absl::OkStatus();
    list += std::string(list.empty() ? "one of " : ", ") + a;
  }
  return InvalidOption("hmm", field, v, list);
}

absl::StatusOr<HmmConfig> ParseConfig(std::string_view text) {
  PMON_ASSIGN_OR_RETURN(HmmConfig c, ParseOptions<HmmConfig>(text, "hmm", HmmRules()));
  PMON_RETURN_IF_ERROR(OneOf("topology", c.topology(), {"paper", "left_to_right", "ergodic"}));
  if (c.topology() == "paper" && c.states() != kPaperStates) {
    return InvalidField("hmm.states", c.states(), "7 with topology \"paper\"");
  }
  PMON_RETURN_IF_ERROR(
      OneOf("covariance", c.covariance(), {"full", "diagonal", "shrinkage", "floor"}));
  PMON_RETURN_IF_ERROR(OneOf("init", c.init(), {"paper", "segments"}));
  if (c.init() == "paper" && c.states() != kPaperStates) {
    return InvalidField("hmm.init", c.init(), "\"paper\" needs 7 states; use \"segments\"");
  }
  PMON_RETURN_IF_ERROR(OneOf("terminal", c.terminal(), {"paper", "none"}));
  if (c.terminal() == "paper" && c.topology() != "paper") {
    return InvalidField("hmm.terminal", c.terminal(),
                        "\"paper\" needs topology \"paper\"; use \"none\"");
  }
  return c;
}

GaussianHmm Topology(const HmmConfig& c) {
  GaussianHmm m = c.topology() == "paper"           ? PaperTopology()
                  : c.topology() == "left_to_right" ? LeftToRight(c.states())
                                                    : Ergodic(c.states());
  if (c.terminal() == "none") m.final.resize(0);
  return m;
}

class HmmMonitor final : public MonitorPlugin {
 public:
  PluginInfo Info() const override {
    return {"hmm", "1.0.0",
            "Gaussian HMM per event (Hovland & McCarragher 1998): Baum-Welch, forward scoring",
            kNeedsFeatures, true};
  }

  absl::Status Configure(std::string_view json, const TaskModel& task) override {
    PMON_ASSIGN_OR_RETURN(HmmConfig c, ParseConfig(json));
    config_ = c;
    task_ = &task;
    models_.clear();
    dim_ = 0;
    return absl::OkStatus();
  }

  absl::StatusOr<TrainReport> Train(const TrainingSet& set) override {
    const auto t0 = std::chrono::steady_clock::now();
    const int events = task_->num_events();
    int dim = -1;
    std::vector<std::vector<int>> per_event(events);
    for (std::size_t i = 0; i < set.examples.size(); ++i) {
      const LabelledWindow& ex = set.examples[i];
      const std::string where = "examples[" + std::to_string(i) + "]";
      if (ex.event < 0 || ex.event >= events) {
        return InvalidField(where + ".event", ex.event, "0 <= event < " + std::to_string(events));
      }
      const FeatureView& f = ex.window.features;
      if (f.empty() || f.data == nullptr || f.dim < 1) {
        return InvalidField(where + ".window.features", "empty", "T >= 1 frames of D >= 1");
      }
      if (dim < 0) dim = f.dim;
      if (f.dim != dim) {
        return InvalidField(where + ".window.features.dim", f.dim,
                            "equal to the first example's " + std::to_string(dim));
      }
      for (int k = 0; k < f.frames * f.dim; ++k) {
        if (!std::isfinite(f.data[k])) {
          return InvalidField(where + ".window.features[" + std::to_string(k) + "]", f.data[k],
                              "finite");
        }
      }
      per_event[ex.event].push_back(static_cast<int>(i));
    }
    if (dim < 0) return InvalidField("examples", 0, "at least one labelled window");
    if (dim > kMaxDim) return InvalidField("features.dim", dim, "<= " + std::to_string(kMaxDim));

    const TrainOptions options = Options(config_);
    std::vector<std::optional<CompiledHmm>> models(events);
    TrainReport report;
    int trained = 0;
    for (int e = 0; e < events; ++e) {
      if (per_event[e].empty()) continue;
      std::vector<const double*> blocks;
      std::vector<int> lengths;
      for (int i : per_event[e]) {
        blocks.push_back(set.examples[i].window.features.data);
        lengths.push_back(set.examples[i].window.features.frames);
      }
      const SequenceSet data = SequenceSet::FromRowMajor(blocks, lengths, dim);
      const std::string name = task_->event(e).name();
      auto init = config_.init() == "paper" ? InitPaper(Topology(config_), data, options)
                                            : InitSegments(Topology(config_), data, options);
      if (!init.ok())
        return absl::Status(init.status().code(),
                            "event " + name + ": " + std::string(init.status().message()));
      GaussianHmm model = *std::move(init);
      auto bw = BaumWelch::Create(data, dim, options);
      if (!bw.ok())
        return absl::Status(bw.status().code(),
                            "event " + name + ": " + std::string(bw.status().message()));
      auto summary = bw->Fit(model);
      if (!summary.ok()) {
        return absl::Status(summary.status().code(),
                            "event " + name + " (" + std::to_string(data.size()) +
                                " examples): " + std::string(summary.status().message()));
      }
      auto compiled = CompiledHmm::Compile(model);
      if (!compiled.ok())
        return absl::Status(compiled.status().code(),
                            "event " + name + ": " + std::string(compiled.status().message()));
      models[e] = *std::move(compiled);
      ModelTrainReport m;
      m.event = name;
      m.examples = data.size();
      m.iterations = static_cast<int>(summary->iterations.size());
      m.final_score = summary->final_log_likelihood / data.size();
      for (const auto& it : summary->iterations)
        m.scores.push_back(it.log_likelihood / data.size());
      m.converged = summary->converged;
      report.models.push_back(std::move(m));
      ++trained;
    }
    models_ = std::move(models);
    dim_ = dim;
    report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::ostringstream os;
    os << "hmm: " << trained << " of " << events << " events trained (" << (events - trained)
       << " without examples score -inf), D = " << dim << ", covariance " << config_.covariance()
       << ", " << report.seconds << " s";
    report.summary = os.str();
    return report;
  }

  bool trained() const override { return dim_ > 0; }

  RecognizeCode Recognize(const EventWindow& window, std::span<const int> admissible,
                          Recognition& out) const override {
    const auto t0 = std::chrono::steady_clock::now();
    const int events = static_cast<int>(models_.size());
    if (RecognizeCode c = CheckRecognizeInput(window, admissible, out, events, dim_);
        c != RecognizeCode::kOk)
      return c;
    const FeatureView& f = window.features;
    const int frames =
        config_.anytime_frames() > 0 ? std::min(config_.anytime_frames(), f.frames) : f.frames;
    const bool complete = frames == f.frames;
    for (std::size_t i = 0; i < admissible.size(); ++i) {
      const int e = admissible[i];
      out.log_scores[i] = models_[e] ? models_[e]->ScoreFrames(f.data, frames, complete) : kNegInf;
    }
    return FinishRecognition(admissible, t0, out);
  }

  absl::StatusOr<std::string> SaveModel() const override {
    Json j;
    j["config"] = Json::parse(MessageToJson(config_));
    j["dim"] = dim_;
    j["events"] = static_cast<int>(models_.size());
    Json models = Json::object();
    for (std::size_t e = 0; e < models_.size(); ++e) {
      if (!models_[e]) continue;
      models[std::to_string(e)] = Json{{"event", task_->event(static_cast<int>(e)).name()},
                                       {"model", Json::parse(ModelToJson(models_[e]->model()))}};
    }
    j["models"] = models;
    return WrapModelBlob(kKind, kPayloadVersion, j.dump());
  }

  absl::Status LoadModel(std::string_view bytes) override {
    PMON_ASSIGN_OR_RETURN(std::string_view payload, UnwrapModelBlob(bytes, kKind, kPayloadVersion));
    const Json j = Json::parse(payload, nullptr, false);
    if (j.is_discarded() || !j.is_object())
      return absl::DataLossError("hmm model: payload is not JSON");
    if (!j.contains("dim") || !j["dim"].is_number_integer() || !j.contains("models") ||
        !j["models"].is_object() || !j.contains("config") || !j.contains("events")) {
      return absl::DataLossError("hmm model: payload lacks dim/events/models/config");
    }
    const int events = task_->num_events();
    if (j["events"] != events) {
      return InvalidField("model.events", j["events"].dump(),
                          "equal to the task's " + std::to_string(events));
    }
    // The saved configuration is checked but not adopted: recognition settings (anytime_frames)
    // stay as configured.
    PMON_RETURN_IF_ERROR(ParseConfig(j["config"].dump()).status());
    const int dim = j["dim"].get<int>();
    std::vector<std::optional<CompiledHmm>> models(events);
    for (const auto& [key, value] : j["models"].items()) {
      int e = -1;
      try {
        e = std::stoi(key);
      } catch (...) {
      }
      if (e < 0 || e >= events) return InvalidField("model.models", key, "an event index");
      if (!value.contains("event") || value["event"] != task_->event(e).name()) {
        return InvalidField("model.models." + key + ".event", value.value("event", Json("")).dump(),
                            "the task's event " + task_->event(e).name());
      }
      PMON_ASSIGN_OR_RETURN(GaussianHmm m, ModelFromJson(value["model"].dump()));
      if (m.dim() != dim)
        return InvalidField("model.models." + key + ".dim", m.dim(), "equal to dim");
      PMON_ASSIGN_OR_RETURN(CompiledHmm c, CompiledHmm::Compile(m));
      models[e] = std::move(c);
    }
    models_ = std::move(models);
    dim_ = dim;
    return absl::OkStatus();
  }

 private:
  HmmConfig config_;
  const TaskModel* task_ = nullptr;
  std::vector<std::optional<CompiledHmm>> models_;  // per task event; empty optional = no model
  int dim_ = 0;                                     // 0 = not trained
};

std::unique_ptr<MonitorPlugin> CreateHmmMonitor() { return std::make_unique<HmmMonitor>(); }

}  // namespace
}  // namespace pmon::hmm

PMON_EXPORT_MONITOR(pmon::hmm::CreateHmmMonitor)
