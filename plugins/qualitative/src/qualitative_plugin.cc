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
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>

#include "pmon/framework/model_blob.h"
#include "pmon/framework/options.h"
#include "pmon/framework/plugin_export.h"
#include "pmon/framework/plugin_helpers.h"
#include "pmon/framework/status.h"
#include "qualitative_model.h"
#include "qualitative_options.pb.h"

namespace pmon::qualitative {
namespace {

using Json = nlohmann::json;

constexpr std::uint32_t kPayloadVersion = 1;
constexpr char kKind[] = "qualitative";

using Options = v1::QualitativeOptions;

// The rules of QualitativeOptions, one row each, checked on the resolved options (defaults
// filled in).
const OptionTable& Rules() {
  static const OptionTable t = {
      PMON_OPTION_GT(k_sigma, 0),
      PMON_OPTION_LE(k_sigma, 100),
      PMON_OPTION_GT(pre_s, 0),
      PMON_OPTION_LE(pre_s, 5),
      PMON_OPTION_IN(delay_s, 0, 5),
      PMON_OPTION_GT(post_s, 0),
      PMON_OPTION_LE(post_s, 5),
      PMON_OPTION_GT(laplace, 0),
      PMON_OPTION_LE(laplace, 1e6),
      PMON_OPTION_IN(prior_weight, 0, 1e6),
      PMON_OPTION_GT(predict_confidence, 1.0 / 3),
      PMON_OPTION_LT(predict_confidence, 1),  // no score may be -inf
      PMON_OPTION_GT(sigma_floor_n, 0),
      PMON_OPTION_LE(sigma_floor_n, 100),
      PMON_OPTION_GT(sigma_floor_nm, 0),
      PMON_OPTION_LE(sigma_floor_nm, 10),
      PMON_OPTION_IN(deadband_n, 0, 1000),
      PMON_OPTION_IN(deadband_nm, 0, 100),
      PMON_OPTION_GT(accommodation, 0),
      PMON_OPTION_LE(accommodation, 1),
      PMON_OPTION_IN(friction, -1, 2),
  };
  return t;
}

Options ToOptions(const QualitativeConfig& c) {
  Options o;
  o.set_k_sigma(c.k_sigma);
  o.set_pre_s(c.pre_s);
  o.set_delay_s(c.delay_s);
  o.set_post_s(c.post_s);
  o.set_mode(ModeName(c.mode));
  o.set_laplace(c.laplace);
  o.set_prior_weight(c.prior_weight);
  o.set_predict_confidence(c.predict_confidence);
  o.set_sigma_floor_n(c.sigma_floor_n);
  o.set_sigma_floor_nm(c.sigma_floor_nm);
  o.set_deadband_n(c.deadband_n);
  o.set_deadband_nm(c.deadband_nm);
  o.set_accommodation(c.accommodation);
  for (double v : c.sensor_offset_m) o.add_sensor_offset_m(v);
  o.set_friction(c.friction);
  return o;
}

absl::StatusOr<QualitativeConfig> ParseConfig(std::string_view text) {
  PMON_ASSIGN_OR_RETURN(
      Options o,
      ParseOptionsOver<Options>(text, "qualitative", ToOptions(QualitativeConfig{}), Rules()));
  if (o.sensor_offset_m_size() != 2) {
    return InvalidOption("qualitative", "sensor_offset_m",
                         std::to_string(o.sensor_offset_m_size()) + " numbers",
                         "an array of two finite numbers");
  }
  QualitativeConfig c;
  if (o.mode() == "predict") {
    c.mode = Mode::kPredict;
  } else if (o.mode() == "learn") {
    c.mode = Mode::kLearn;
  } else if (o.mode() == "auto") {
    c.mode = Mode::kAuto;
  } else {
    return InvalidOption("qualitative", "mode", o.mode(), "one of predict, learn, auto");
  }
  c.k_sigma = o.k_sigma();
  c.pre_s = o.pre_s();
  c.delay_s = o.delay_s();
  c.post_s = o.post_s();
  c.laplace = o.laplace();
  c.prior_weight = o.prior_weight();
  c.predict_confidence = o.predict_confidence();
  c.sigma_floor_n = o.sigma_floor_n();
  c.sigma_floor_nm = o.sigma_floor_nm();
  c.deadband_n = o.deadband_n();
  c.deadband_nm = o.deadband_nm();
  c.accommodation = o.accommodation();
  c.sensor_offset_m = {o.sensor_offset_m(0), o.sensor_offset_m(1)};
  if (!std::isfinite(c.sensor_offset_m[0]) || !std::isfinite(c.sensor_offset_m[1])) {
    return InvalidOption("qualitative", "sensor_offset_m", "non-finite",
                         "an array of two finite numbers");
  }
  c.friction = o.friction();
  return c;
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
                          Recognition& out) const override {
    const auto t0 = std::chrono::steady_clock::now();
    if (RecognizeCode c = CheckRecognizeInput(window, admissible, out, task_->num_events(), -1);
        c != RecognizeCode::kOk)
      return c;
    Observation obs;
    const RecognizeCode rc = Observe(window, config_, &obs);
    if (rc != RecognizeCode::kOk) return rc;
    for (std::size_t i = 0; i < admissible.size(); ++i) {
      out.log_scores[i] = LogLikelihood(log_prob_[admissible[i]], obs);
    }
    return FinishRecognition(admissible, t0, out);
  }

  absl::StatusOr<std::string> SaveModel() const override {
    Json j;
    j["config"] = Json::parse(MessageToJson(ToOptions(config_)));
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
    PMON_ASSIGN_OR_RETURN(std::string_view payload, UnwrapModelBlob(bytes, kKind, kPayloadVersion));
    const Json j = Json::parse(payload, nullptr, false);
    if (j.is_discarded() || !j.is_object() || !j.contains("config") || !j.contains("counts") ||
        !j["counts"].is_array() || !j.contains("events") || !j.contains("learned")) {
      return absl::DataLossError("qualitative model: payload lacks config/counts/events/learned");
    }
    // Types before values: a JSON value of the wrong type is bad input naming its field, never a
    // json type_error escaping as INTERNAL.
    if (!j["learned"].is_boolean()) {
      return InvalidField("model.learned", j["learned"].dump().substr(0, 60), "true or false");
    }
    if (!j["config"].is_object()) {
      return InvalidField("model.config", j["config"].dump().substr(0, 60), "a JSON object");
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
      if (!v.is_object() || !v.contains("event") || !v["event"].is_string() ||
          v["event"] != task_->event(e).name() || !v.contains("counts") ||
          !v.contains("examples") || !v["examples"].is_number_integer() ||
          v["examples"] < 0 || v["examples"] > std::numeric_limits<int>::max()) {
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
