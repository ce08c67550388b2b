#include "pmon/dec/request_checks.h"

#include <cmath>
#include <string>

#include "pmon/framework/status.h"

namespace pmon::dec {
namespace {

absl::Status Finite(const std::string& field, double v) {
  return std::isfinite(v) ? absl::OkStatus() : InvalidField(field, v, "finite");
}

}  // namespace

absl::Status ValidateRunTaskNumbers(const pmon::v1::RunTaskRequest& r) {
  if (r.has_start_pose()) {
    PMON_RETURN_IF_ERROR(Finite("RunTaskRequest.start_pose.x", r.start_pose().x()));
    PMON_RETURN_IF_ERROR(Finite("RunTaskRequest.start_pose.y", r.start_pose().y()));
    PMON_RETURN_IF_ERROR(Finite("RunTaskRequest.start_pose.theta", r.start_pose().theta()));
  }
  PMON_RETURN_IF_ERROR(Finite("RunTaskRequest.min_confidence", r.min_confidence()));
  PMON_RETURN_IF_ERROR(Finite("RunTaskRequest.event_timeout_factor", r.event_timeout_factor()));
  for (int i = 0; i < r.disturbances_size(); ++i) {
    const auto& d = r.disturbances(i);
    const std::string at = "RunTaskRequest.disturbances[" + std::to_string(i) + "]";
    PMON_RETURN_IF_ERROR(Finite(at + ".dx", d.dx()));
    PMON_RETURN_IF_ERROR(Finite(at + ".dy", d.dy()));
    PMON_RETURN_IF_ERROR(Finite(at + ".dtheta", d.dtheta()));
  }
  return absl::OkStatus();
}

}  // namespace pmon::dec
