#include "pmon/scorbot/sim_backend.h"

#include <algorithm>

#include "absl/strings/str_cat.h"
#include "pmon/framework/status.h"

namespace pmon::scorbot {

absl::StatusOr<std::unique_ptr<SimBackend>> SimBackend::Create(TaskModel task,
                                                               const sim::CellOptions& options) {
  PMON_ASSIGN_OR_RETURN(auto cell,
                        sim::Cell::Create(task, pmon::v1::ScenarioParameters{}, options));
  return std::unique_ptr<SimBackend>(new SimBackend(std::move(task), std::move(cell)));
}

absl::Status SimBackend::Reset(const Episode& e) {
  pmon::v1::ScenarioParameters params;
  if (e.has_scenario) {
    params = e.scenario;
    if (params.approach_angle_rad() != 0.0) {
      return InvalidField("scenario.approach_angle_rad", params.approach_angle_rad(),
                          "unset: the approach is the client's motion (place the workpiece with "
                          "initial_pose)");
    }
    if (params.speed_scale() != 0.0) {
      return InvalidField("scenario.speed_scale", params.speed_scale(),
                          "unset: the speed is the client's command");
    }
    for (const auto& [key, value] : params.extra()) {
      return InvalidField(absl::StrCat("scenario.extra[\"", key, "\"]"), value,
                          "a key the back end knows (sim knows none)");
    }
  }
  params.set_seed(e.seed);
  const auto& ip = task_.proto().initial_pose();
  const Pose pose = e.has_initial_pose ? e.initial_pose : Pose{ip.x(), ip.y(), ip.theta()};
  PMON_RETURN_IF_ERROR(cell_->Reset(pose, params));
  homing_ = homing_done_ = false;
  return absl::OkStatus();
}

absl::Status SimBackend::CheckWorkspace(const Pose& p) const {
  if (cell_->InWorkspace(p)) return absl::OkStatus();
  return absl::OutOfRangeError(absl::StrCat("target = (", p.x, ", ", p.y, ", ", p.theta,
                                            "). Violated constraint: reachable by the arm within "
                                            "its joint limits (workspace)"));
}

void SimBackend::BeginHoming() {
  homing_ = true;
  homing_done_ = false;
}

void SimBackend::SetTwist(const Twist& t) {
  // The driver validated the twist against limits no wider than the cell's.
  cell_->SetCartesianVelocity(t).IgnoreError();
}

bool SimBackend::Step(Sample* out, int* contact_state) {
  if (homing_) {
    homing_done_ = cell_->Home().ok();
    homing_ = false;
  }
  *out = cell_->StepToNextSample();
  *contact_state = cell_->contact_state();
  return true;
}

Pose SimBackend::pose() const { return cell_->workpiece_pose(); }

std::vector<std::string> SimBackend::contacts() const {
  std::vector<std::string> keys = cell_->raw_contacts();
  std::sort(keys.begin(), keys.end());
  return keys;
}

}  // namespace pmon::scorbot
