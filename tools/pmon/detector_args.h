#pragma once
// A --detector flag's value: detector JSON (pipeline.h ParseDetectorConfig), or the path of a
// file holding it (pmon detector calibrate --out). Defined in detector_commands.cc.
//
//   auto det = pmon::cli::DetectorArg("--detector", flag, dataset.header.sample_rate_hz());
#include <string>
#include <string_view>

#include "absl/status/statusor.h"
#include "pmon/framework/event_detector.h"

namespace pmon::cli {

// Absent keys take the paper's values at `rate` Hz. NOT_FOUND when the file cannot be opened;
// INVALID_ARGUMENT for bad JSON or values; FAILED_PRECONDITION when the detector states another
// sample_rate_hz than `rate` (naming both).
absl::StatusOr<DetectorConfig> DetectorArg(std::string_view flag, const std::string& value,
                                           double rate);

}  // namespace pmon::cli
