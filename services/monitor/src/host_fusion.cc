// MonitorHost, fusion half: the installed fusion, each stream's copy of it, Calibrate and the
// policy switch.
#include <cstdio>

#include "pmon/framework/atomic_file.h"
#include "pmon/framework/config.h"
#include "pmon/framework/fusion_calibration.h"
#include "pmon/framework/status.h"
#include "pmon/monitor/monitor_host.h"

namespace pmon::monitor {
namespace fs = std::filesystem;

std::string InstalledFusion::Describe() const {
  std::string d = Policy();
  if (!source.empty()) d += ": " + source;
  if (!message.empty()) d += (source.empty() ? ": " : "; ") + message;
  return d;
}

// ---- HostFusion.

void HostFusion::Refresh(const std::shared_ptr<const InstalledFusion>& f) {
  if (f == installed_) return;
  installed_ = f;
  policy_ = f && f->fusion ? &*f->fusion : nullptr;
}

std::string HostFusion::name() const { return policy_ ? policy_->name() : product_.name(); }

void HostFusion::Fuse(std::span<const MonitorAnswer> outputs, FusedVerdict& out) const {
  product_.Fuse(outputs, out);
}

void HostFusion::FuseInState(int state, std::span<const MonitorAnswer> outputs,
                             FusedVerdict& out) const {
  if (policy_) {
    policy_->FuseInState(state, outputs, out);
  } else {
    product_.Fuse(outputs, out);
  }
}

bool HostFusion::sequential() const { return policy_ && policy_->sequential(); }

void HostFusion::Decide(int state, int num_monitors,
                        const std::function<const MonitorAnswer&(int monitor)>& run,
                        FusedVerdict& out) const {
  if (policy_) policy_->Decide(state, num_monitors, run, out);
}

// ---- The host's fusion.

absl::StatusOr<std::string> MonitorHost::InstallFusion(std::shared_ptr<const FusionModel> model,
                                                       std::string_view policy, std::string source,
                                                       std::string message) {
  std::lock_guard<std::mutex> admin(admin_mu_);
  return InstallFusionLocked(std::move(model), policy, std::move(source), std::move(message));
}

absl::StatusOr<std::string> MonitorHost::InstallFusionLocked(
    std::shared_ptr<const FusionModel> model, std::string_view policy_name, std::string source,
    std::string message, std::shared_ptr<const novelty::MonitorNovelty> novelty) {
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
      return absl::InvalidArgumentError("policy: " + std::string(policy.status().message()));
    }
    std::vector<std::string> names;
    {
      std::lock_guard<std::mutex> l(mu_);
      names = NamesLocked();
    }
    PMON_ASSIGN_OR_RETURN(PolicyFusion pf, PolicyFusion::Create(model, *policy, names));
    f->model = std::move(model);
    f->fusion.emplace(std::move(pf));
    f->novelty = std::move(novelty);
    f->source = std::move(source);
    f->message = std::move(message);
  }
  {
    std::lock_guard<std::mutex> l(mu_);
    fusion_ = f;
  }
  return f->Describe();
}

std::string MonitorHost::NoteRetrainedLocked(const std::string& plugin) {
  if (!fusion_->model) {
    return "product: the plain product rule (no calibration set given: call Calibrate to fuse "
           "calibrated)";
  }
  auto f = std::make_shared<InstalledFusion>(*fusion_);
  f->message = "kept; its calibration predates the model of '" + plugin +
               "' trained by this call (call Calibrate to recalibrate)";
  fusion_ = f;
  return f->Describe();
}

absl::StatusOr<CalibrateResult> MonitorHost::Calibrate(const CalibrateRequest& req) {
  std::lock_guard<std::mutex> admin(admin_mu_);
  std::vector<std::string> names;
  std::shared_ptr<const InstalledFusion> installed;
  {
    std::lock_guard<std::mutex> l(mu_);
    names = NamesLocked();
    installed = fusion_;
  }
  // Every check first: a bad request changes nothing.
  if (!req.policy.empty()) {
    if (auto p = ParsePolicy(req.policy, names); !p.ok()) {
      return absl::InvalidArgumentError("policy: " + std::string(p.status().message()));
    }
  }
  PMON_ASSIGN_OR_RETURN(
      FusionOptions options,
      FusionOptionsFromMessage(req.options.value_or(v1::FusionOptions()), names, "options"));
  CalibrateResult result;
  if (req.dataset_path.empty()) {
    if (req.policy.empty()) {
      return InvalidField("dataset_path", "''",
                          "a calibration dataset, or a policy to switch to (policy)");
    }
    if (req.options) {
      return absl::InvalidArgumentError(
          "options is given without dataset_path: the options apply to a calibration");
    }
    if (req.policy == "product") {
      PMON_ASSIGN_OR_RETURN(result.fusion,
                            InstallFusionLocked(nullptr, "product", "",
                                                "the plain product rule (switched by Calibrate: "
                                                "policy \"product\")"));
      return result;
    }
    if (!installed->model) {
      return absl::FailedPreconditionError(
          "policy = '" + req.policy +
          "' needs a calibrated fusion model: give dataset_path (a calibration dataset), or "
          "start the server with --fusion FILE");
    }
    PMON_ASSIGN_OR_RETURN(result.fusion,
                          InstallFusionLocked(installed->model, req.policy, installed->source,
                                              "policy switched by Calibrate, calibration kept",
                                              installed->novelty));
    return result;
  }
  if (req.save_model && config_.model_dir.empty()) {
    return absl::FailedPreconditionError(
        "save_model: no model directory configured (--model-dir)");
  }
  if (names.empty()) return absl::FailedPreconditionError("calibration: no plugin loaded");
  if (names.size() > static_cast<std::size_t>(kMaxFusionMonitors)) {
    return absl::FailedPreconditionError("calibration: " + std::to_string(names.size()) +
                                         " plugins loaded, the fusion takes at most " +
                                         std::to_string(kMaxFusionMonitors));
  }
  for (const auto& n : names) {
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
  absl::StatusOr<Dataset> dataset =
      ReadClientDataset("CalibrateRequest.dataset_path", req.dataset_path.string());
  if (!dataset.ok()) return dataset.status();
  PMON_RETURN_IF_ERROR(CheckRate(*dataset, "calibration dataset"));
  PMON_ASSIGN_OR_RETURN(std::unique_ptr<FeatureStage> stage, MakeStage());
  PMON_ASSIGN_OR_RETURN(WindowSet windows, Windows(*dataset, *stage, /*training=*/false));
  const std::shared_ptr<const MonitorSet> set = Current();
  std::vector<std::vector<MonitorAnswer>> answers;
  for (const auto& e : set->monitors) {
    GuardedMonitor g(e.plugin);
    answers.push_back(RecognizeEach(g, task_, windows.windows));
  }
  absl::StatusOr<FusionCalibration> cal =
      CalibrateFusion(task_, names, answers, windows.windows, options);
  if (!cal.ok()) {
    return absl::Status(cal.status().code(), "dataset_path '" + req.dataset_path.string() +
                                                 "': " + std::string(cal.status().message()));
  }
  // "None of these": the novelty of the same answers (docs/standalone.md). A monitor set none
  // of whose scores allow it runs without (the reason goes into the summary).
  std::vector<int> window_state, window_event;
  for (const LabelledWindow& w : windows.windows) {
    window_event.push_back(w.event);
    window_state.push_back(task_.event_from(w.event));
  }
  absl::StatusOr<novelty::MonitorNovelty> nov = novelty::MonitorNovelty::Fit(
      task_, names, answers, window_state, window_event,
      {.false_alarm_rate = novelty::kDefaultFalseAlarmRate});
  std::shared_ptr<const novelty::MonitorNovelty> shared_novelty;
  if (nov.ok()) shared_novelty = std::make_shared<const novelty::MonitorNovelty>(*std::move(nov));
  std::string summary;
  for (std::size_t j = 0; j < names.size(); ++j) {
    char buf[128];
    std::snprintf(buf, sizeof buf, "%s%s %.1f %% at %.1f us", j ? ", " : "", names[j].c_str(),
                  100.0 * cal->accuracy[j], cal->cost_us[j]);
    summary += buf;
  }
  result.windows = cal->windows;
  result.summary = summary;
  auto shared = std::make_shared<const FusionModel>(std::move(cal->model));
  if (req.save_model) {
    std::error_code ec;
    fs::create_directories(config_.model_dir, ec);
    result.model_path = config_.model_dir / "fusion.json";
    PMON_RETURN_IF_ERROR(WriteFileAtomically(result.model_path, shared->ToJson()));
    summary += "; model saved to " + result.model_path.string();
  }
  const std::string policy = req.policy.empty() ? "controller" : req.policy;
  PMON_ASSIGN_OR_RETURN(result.fusion,
                        InstallFusionLocked(std::move(shared), policy,
                                            "calibrated on " + req.dataset_path.string() + " (" +
                                                std::to_string(result.windows) + " windows)",
                                            "monitors alone on the calibration set: " + summary +
                                                "; " +
                                                (shared_novelty ? shared_novelty->Describe()
                                                                : "no novelty (" +
                                                                      std::string(nov.status().message()) + ")"),
                                            shared_novelty));
  result.fusion = InstallEarlyLocked(windows.windows, *stage);  // early verdicts (host_early.cc)
  return result;
}

FusionReport MonitorHost::Fusion() const {
  const std::shared_ptr<const InstalledFusion> f = CurrentFusion();
  FusionReport r;
  r.policy = f->Policy();
  r.calibrated = f->model != nullptr;
  r.source = f->source;
  r.message = f->message;
  if (f->model) {
    r.monitors = f->model->monitors();
    r.mean_compute_us = f->model->cost_us();
  }
  return r;
}

}  // namespace pmon::monitor
