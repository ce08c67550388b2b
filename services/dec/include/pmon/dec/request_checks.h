#pragma once
// The numbers of a RunTaskRequest, checked at the edge before any motion (issue 17: a NaN start
// pose used to be accepted and fail later, at the driver's reset): start_pose finite;
// min_confidence and event_timeout_factor finite (0 means the default, as the proto says);
// every disturbance's offsets finite. INVALID_ARGUMENT naming the field, value and rule.
// Which events, kinds and ranges are valid is Controller::Resolve's (it calls this).
//
//   PMON_RETURN_IF_ERROR(ValidateRunTaskNumbers(request));

#include "absl/status/status.h"
#include "pmon/v1/controller.pb.h"

namespace pmon::dec {

absl::Status ValidateRunTaskNumbers(const pmon::v1::RunTaskRequest& request);

}  // namespace pmon::dec
