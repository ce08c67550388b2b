#pragma once
// The monitor server's edge: pmon.v1 messages ⇄ the host's domain types (monitor_host.h,
// framework/pipeline.h), and the checks a request gets before the host sees it. The one file
// where both sides meet; nothing here holds state.

#include <cstdint>

#include "absl/status/status.h"
#include "pmon/monitor/monitor_host.h"
#include "pmon/v1/monitor.pb.h"

namespace pmon::monitor {

void ToProto(const PluginReport& in, v1::PluginStatus* out);
void ToProto(const FusionReport& in, v1::FusionStatus* out);
void ToProto(const HostStats& in, const TaskModel& task, v1::Stats* out);
void ToProto(const TrainStep& in, v1::TrainProgress* out);
void ToProto(const CalibrateResult& in, const FusionReport& fusion, v1::CalibrateResponse* out);
void ToProto(const TaskModel& task, const EventNotice& in, v1::EventDetected* out);
// `server_ns`: from the batch (or request) that completed the window to the verdict.
void ToProto(const TaskModel& task, const PipelineVerdict& in, std::int64_t server_ns,
             v1::Verdict* out);

CalibrateRequest FromProto(const v1::CalibrateRequest& in);

// Stamps against the server's rate: FAILED_PRECONDITION naming both rates when the batch's
// smallest step between consecutive stamps is not in (1 − kRateBand, 1 + kRateBand] nominal
// periods. Batches of fewer than two samples are not checked. The stamps must already be strictly
// increasing (ValidateBatch).
//
// Why the smallest step: dropped samples make some steps longer (gaps, which SampleRing counts);
// they never make every step of a batch longer than 1.5 periods (its gap tolerance) or any step
// shorter than half a period. A stream at another rate does one or the other on every step — a
// 200 Hz stream into a 500 Hz server steps 2.5 periods, a 1 kHz one half a period.
inline constexpr double kRateBand = 0.5;
absl::Status CheckStampRate(const v1::SensorBatch& batch, double sample_rate_hz);

// The batch's frame against the task's (docs/frames.md): INVALID_ARGUMENT naming both when both
// are given and differ; an empty frame_id or wrench_frame is not checked.
absl::Status CheckBatchFrame(const v1::SensorBatch& batch, const TaskModel& task);

}  // namespace pmon::monitor
