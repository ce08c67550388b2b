// The "qualitative" monitor, after McCarragher & Asada (1993): per admissible event a template of
// qualitative changes (−, 0, +) of Fx, Fy and Mz across the event. The measured change of each
// component — the mean of a short window after the onset minus the mean of a short window before
// it (the host's pre-trigger samples) — is quantised with a dead-band of k_sigma · σ, σ the noise
// of that component estimated from the pre-onset window. The score of an event is the
// log-likelihood of the three observed symbols under the event's per-symbol probabilities; the
// probabilities come from a template predicted from the task's geometry and the event's commanded
// motion (mode "predict"), from symbol counts in the training data (mode "learn"), or both (mode
// "auto": the predicted symbol is a Dirichlet prior of prior_weight pseudo-examples, the counts
// update it). docs/qualitative.md describes the model and what it ignores.
//
// Recognize is allocation-free and thread-safe: stack scratch; the tables are read-only once
// configured, trained or loaded.
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <nlohmann/json.hpp>
#include <sstream>

#include "pmon/framework/model_blob.h"
#include "pmon/framework/plugin_export.h"
#include "pmon/framework/status.h"
#include "qualitative_model.h"

namespace pmon::qualitative {
namespace {

using Json = nlohmann::json;

constexpr std::uint32_t kPayloadVersion = 1;
constexpr char kKind[] = "qualitative";

absl::Status ReadNumber(const Json& j, const char* key, double* out, double lo, bool lo_open,
                        double hi) {
  if (!j.contains(key)) return absl::OkStatus();
  const Json& v = j[key];
  const std::string field = std::string("qualitative.") + key;
  if (!v.is_number()) return InvalidField(field, v.dump(), "a number");
  const double x = v.get<double>();
  const bool ok = std::isfinite(x) && (lo_open ? x > lo : x >= lo) && x <= hi;
  if (!ok) {
    std::ostringstream os;
    os << lo << (lo_open ? " < " : " <= ") << "value <= " << hi;
    return InvalidField(field, v.dump(), os.str());
  }
  *out = x;
  return absl::OkStatus();
}

absl::StatusOr<QualitativeConfig> ParseConfig(std::string_view text) {
  const Json j = Json::parse(text.empty() ? std::string_view("{}") : text, nullptr, false);
  if (j.is_discarded())
    return InvalidField("qualitative", std::string(text.substr(0, 40)), "valid JSON");
  if (!j.is_object()) return InvalidField("qualitative", j.dump(), "a JSON object");
  static const char* kKeys[] = {
      "k_sigma",       "pre_s",           "delay_s",      "post_s",
      "mode",          "laplace",         "prior_weight", "predict_confidence",
      "sigma_floor_n", "sigma_floor_nm",  "deadband_n",   "deadband_nm",
      "accommodation", "sensor_offset_m", "friction"};
  for (const auto& [key, value] : j.items()) {
    if (std::find_if(std::begin(kKeys), std::end(kKeys), [&](const char* k) { return key == k; }) ==
        std::end(kKeys)) {
      return InvalidField("qualitative." + key, value.dump(), "a known field");
    }
  }
  QualitativeConfig c;
  PMON_RETURN_IF_ERROR(ReadNumber(j, "k_sigma", &c.k_sigma, 0, true, 100));
  PMON_RETURN_IF_ERROR(ReadNumber(j, "pre_s", &c.pre_s, 0, true, 5));
  PMON_RETURN_IF_ERROR(ReadNumber(j, "delay_s", &c.delay_s, 0, false, 5));
  PMON_RETURN_IF_ERROR(ReadNumber(j, "post_s", &c.post_s, 0, true, 5));
  PMON_RETURN_IF_ERROR(ReadNumber(j, "laplace", &c.laplace, 0, true, 1e6));
  PMON_RETURN_IF_ERROR(ReadNumber(j, "prior_weight", &c.prior_weight, 0, false, 1e6));
  PMON_RETURN_IF_ERROR(
      ReadNumber(j, "predict_confidence", &c.predict_confidence, 1.0 / 3, true, 1));
  PMON_RETURN_IF_ERROR(ReadNumber(j, "sigma_floor_n", &c.sigma_floor_n, 0, true, 100));
  PMON_RETURN_IF_ERROR(ReadNumber(j, "sigma_floor_nm", &c.sigma_floor_nm, 0, true, 10));
  PMON_RETURN_IF_ERROR(ReadNumber(j, "deadband_n", &c.deadband_n, 0, false, 1000));
  PMON_RETURN_IF_ERROR(ReadNumber(j, "deadband_nm", &c.deadband_nm, 0, false, 100));
  PMON_RETURN_IF_ERROR(ReadNumber(j, "accommodation", &c.accommodation, 0, true, 1));
  PMON_RETURN_IF_ERROR(ReadNumber(j, "friction", &c.friction, -1, false, 2));
  if (c.predict_confidence >= 1.0) {
    return InvalidField("qualitative.predict_confidence", c.predict_confidence,
                        "< 1 (no score may be -inf)");
  }
  if (j.contains("mode")) {
    if (!j["mode"].is_string())
      return InvalidField("qualitative.mode", j["mode"].dump(), "a string");
    const std::string m = j["mode"].get<std::string>();
    if (m == "predict") {
      c.mode = Mode::kPredict;
    } else if (m == "learn") {
      c.mode = Mode::kLearn;
    } else if (m == "auto") {
      c.mode = Mode::kAuto;
    } else {
      return InvalidField("qualitative.mode", m, "one of predict, learn, auto");
    }
  }
  if (j.contains("sensor_offset_m")) {
    const Json& v = j["sensor_offset_m"];
    if (!v.is_array() || v.size() != 2 || !v[0].is_number() || !v[1].is_number() ||
        !std::isfinite(v[0].get<double>()) || !std::isfinite(v[1].get<double>())) {
      return InvalidField("qualitative.sensor_offset_m", v.dump(),
                          "an array of two finite numbers");
    }
    c.sensor_offset_m = {v[0].get<double>(), v[1].get<double>()};
  }
  return c;
}

Json ConfigToJson(const QualitativeConfig& c) {
  return Json{{"k_sigma", c.k_sigma},
              {"pre_s", c.pre_s},
              {"delay_s", c.delay_s},
              {"post_s", c.post_s},
              {"mode", ModeName(c.mode)},
              {"laplace", c.laplace},
              {"prior_weight", c.prior_weight},
              {"predict_confidence", c.predict_confidence},
              {"sigma_floor_n", c.sigma_floor_n},
              {"sigma_floor_nm", c.sigma_floor_nm},
              {"deadband_n", c.deadband_n},
              {"deadband_nm", c.deadband_nm},
              {"accommodation", c.accommodation},
              {"sensor_offset_m", c.sensor_offset_m},
              {"friction", c.friction}};
}

class QualitativeMonitor final : public MonitorPlugin {
 public:
  PluginInfo Info() const override {
    return {"qualitative", "1.0.0",
            "Qualitative (-,0,+) wrench-change templates per event (McCarragher & Asada 1993), "
            "predicted from the task geometry and/or learned",
            kNeedsWrench | kNeedsGeometry, true};
  }

  absl::Status Configure(std::string_view json, const TaskModel& task) override {
    PMON_ASSIGN_OR_RETURN(QualitativeConfig c, ParseConfig(json));
    PMON_ASSIGN_OR_RETURN(std::vector<Template> predicted, PredictTemplates(task, c));
    config_ = c;
    task_ = &task;
    predicted_ = std::move(predicted);
    counts_.assign(task.num_events(), {});
    examples_.assign(task.num_events(), 0);
    learned_ = false;
    Rebuild();
    return absl::OkStatus();
  }

  absl::StatusOr<TrainReport> Train(const TrainingSet& set) override {
    if (task_ == nullptr)
      return absl::FailedPreconditionError("qualitative: Train before Configure");
    const auto t0 = std::chrono::steady_clock::now();
    const int events = task_->num_events();
    std::vector<std::array<std::array<int, 3>, kQualAxes>> counts(events);
    std::vector<int> examples(events, 0);
    for (std::size_t i = 0; i < set.examples.size(); ++i) {
      const LabelledWindow& ex = set.examples[i];
      const std::string where = "examples[" + std::to_string(i) + "]";
      if (ex.event < 0 || ex.event >= events) {
        return InvalidField(where + ".event", ex.event, "0 <= event < " + std::to_string(events));
      }
      Observation obs;
      const RecognizeCode rc = Observe(ex.window, config_, &obs);
      if (rc != RecognizeCode::kOk) {
        return InvalidField(where + ".window", RecognizeCodeName(rc),
                            "onset_index >= pre_s * rate and >= (delay_s + post_s) * rate samples "
                            "after it, finite wrench");
      }
      for (int a = 0; a < kQualAxes; ++a) ++counts[ex.event][a][obs.symbol[a] + 1];
      ++examples[ex.event];
    }
    if (set.examples.empty()) return InvalidField("examples", 0, "at least one labelled window");
    counts_ = std::move(counts);
    examples_ = std::move(examples);
    learned_ = true;
    Rebuild();
    TrainReport report;
    for (int e = 0; e < events; ++e) {
      if (examples_[e] == 0) continue;
      ModelTrainReport m;
      m.event = task_->event(e).name();
      m.examples = examples_[e];
      m.converged = true;
      report.models.push_back(std::move(m));
    }
    report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::ostringstream os;
    os << "qualitative: symbol counts of " << set.examples.size() << " windows, mode "
       << ModeName(config_.mode) << ", " << report.seconds << " s";
    report.summary = os.str();
    return report;
  }

  bool trained() const override {
    return task_ != nullptr && (config_.mode != Mode::kLearn || learned_);
  }

  RecognizeCode Recognize(const EventWindow& window, std::span<const int> admissible,
                          Recognition& out) override {
    if (!trained()) return RecognizeCode::kNotTrained;
    const auto t0 = std::chrono::steady_clock::now();
    if (out.log_scores.size() < admissible.size()) return RecognizeCode::kBadInput;
    Observation obs;
    const RecognizeCode rc = Observe(window, config_, &obs);
    if (rc != RecognizeCode::kOk) return rc;
    const int events = task_->num_events();
    for (std::size_t i = 0; i < admissible.size(); ++i) {
      const int e = admissible[i];
      if (e < 0 || e >= events) return RecognizeCode::kBadInput;
      out.log_scores[i] = LogLikelihood(log_prob_[e], obs);
    }
    out.best = ArgmaxConfidence(out.log_scores.first(admissible.size()), &out.confidence);
    out.compute_ns =
        std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - t0)
            .count();
    return RecognizeCode::kOk;
  }

  absl::StatusOr<std::string> SaveModel() const override {
    if (!trained()) return absl::FailedPreconditionError("qualitative: no model to save");
    Json j;
    j["config"] = ConfigToJson(config_);
    j["task"] = task_->name();
    j["events"] = task_->num_events();
    j["learned"] = learned_;
    Json counts = Json::array();
    for (int e = 0; e < task_->num_events(); ++e) {
      counts.push_back(Json{
          {"event", task_->event(e).name()}, {"examples", examples_[e]}, {"counts", counts_[e]}});
    }
    j["counts"] = counts;
    return WrapModelBlob(kKind, kPayloadVersion, j.dump());
  }

  absl::Status LoadModel(std::string_view bytes) override {
    if (task_ == nullptr)
      return absl::FailedPreconditionError("qualitative: LoadModel before Configure");
    PMON_ASSIGN_OR_RETURN(std::string_view payload, UnwrapModelBlob(bytes, kKind, kPayloadVersion));
    const Json j = Json::parse(payload, nullptr, false);
    if (j.is_discarded() || !j.is_object() || !j.contains("config") || !j.contains("counts") ||
        !j["counts"].is_array() || !j.contains("events") || !j.contains("learned")) {
      return absl::DataLossError("qualitative model: payload lacks config/counts/events/learned");
    }
    const int events = task_->num_events();
    if (j["events"] != events || j["counts"].size() != static_cast<std::size_t>(events)) {
      return InvalidField("model.events", j["events"].dump(),
                          "equal to the task's " + std::to_string(events));
    }
    PMON_ASSIGN_OR_RETURN(QualitativeConfig c, ParseConfig(j["config"].dump()));
    PMON_ASSIGN_OR_RETURN(std::vector<Template> predicted, PredictTemplates(*task_, c));
    std::vector<std::array<std::array<int, 3>, kQualAxes>> counts(events);
    std::vector<int> examples(events, 0);
    for (int e = 0; e < events; ++e) {
      const Json& v = j["counts"][e];
      if (!v.is_object() || v.value("event", "") != task_->event(e).name() ||
          !v.contains("counts") || !v.contains("examples") || !v["examples"].is_number_integer()) {
        return InvalidField("model.counts[" + std::to_string(e) + "]", v.dump().substr(0, 60),
                            "{event: " + task_->event(e).name() + ", examples, counts}");
      }
      try {
        counts[e] = v["counts"].get<std::array<std::array<int, 3>, kQualAxes>>();
      } catch (...) {
        return InvalidField("model.counts[" + std::to_string(e) + "].counts",
                            v["counts"].dump().substr(0, 60), "3 axes x 3 symbol counts");
      }
      examples[e] = v["examples"].get<int>();
      for (const auto& axis : counts[e]) {
        for (int n : axis) {
          if (n < 0) return InvalidField("model.counts[" + std::to_string(e) + "]", n, ">= 0");
        }
      }
    }
    config_ = c;
    predicted_ = std::move(predicted);
    counts_ = std::move(counts);
    examples_ = std::move(examples);
    learned_ = j["learned"].get<bool>();
    Rebuild();
    return absl::OkStatus();
  }

 private:
  void Rebuild() {
    log_prob_.assign(task_->num_events(), {});
    for (int e = 0; e < task_->num_events(); ++e) {
      log_prob_[e] = SymbolLogProbabilities(config_, predicted_[e], counts_[e]);
    }
  }

  QualitativeConfig config_;
  const TaskModel* task_ = nullptr;
  std::vector<Template> predicted_;
  std::vector<std::array<std::array<int, 3>, kQualAxes>> counts_;  // [event][axis][symbol+1]
  std::vector<int> examples_;
  std::vector<LogProbTable> log_prob_;
  bool learned_ = false;
};

std::unique_ptr<MonitorPlugin> CreateQualitativeMonitor() {
  return std::make_unique<QualitativeMonitor>();
}

}  // namespace
}  // namespace pmon::qualitative

PMON_EXPORT_MONITOR(pmon::qualitative::CreateQualitativeMonitor)
