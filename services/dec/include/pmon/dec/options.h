#pragma once
// The DEC's options (pmon-dec's flags; docs/dec.md) and their validation.
//
//   ControllerOptions o;
//   o.scorbot_address = "127.0.0.1:50051";
//   o.monitor_address = "127.0.0.1:50052";
//   if (absl::Status s = ValidateOptions(o); !s.ok()) … // names the field, the value, the rule

#include <filesystem>
#include <string>

#include "absl/status/status.h"
#include "pmon/geometry/transfer.h"

namespace pmon::dec {

// A verdict must come within the observation window plus this much simulated time after the
// trigger, else the step is a timeout (the monitor is late or the stream is broken).
inline constexpr double kVerdictGraceS = 1.0;

struct ControllerOptions {
  std::string scorbot_address;   // HOST:PORT of pmon-scorbot (started with --clock on-demand)
  std::string monitor_address;   // HOST:PORT of pmon-monitor
  std::filesystem::path task;    // the task file, the same one the driver and the monitor use
  double rpc_deadline_s = 10.0;  // every unary call and sensor-stream chunk
  int chunk_samples = 10;        // samples per StreamSensors call (20 ms at 500 Hz)
  // The driver's sensor rate, Hz, and the monitor's observation window (trigger → verdict), s:
  // pmon-monitor's detector window (the paper's T·W = 4 × 64 samples at 500 Hz = 0.512 s). Set
  // them to the monitor's and the driver's configuration when those change.
  double sample_rate_hz = 500.0;
  double window_s = 0.512;
  double pace = 1.0;             // × real time; 0 runs as fast as the cell computes
  double settle_s = 0.6;         // at rest after the reset, before the first primitive
  double hold_s = 0.3;           // safe hold before a re-check
  // From the trigger to the verdict: "continue" the primitive (the training examples do the same),
  // "translate" (the primitive without its rotation: a rotation "until contact" ends at the
  // contact) or "stop" (zero velocity).
  std::string after_trigger = "translate";
  // "translate" keeps the primitive's rotation this long after the trigger: a trigger often comes
  // at the start of the rotation (the commanded motion loads the contact), before the event itself
  // (e5: ~0.4 s later), while a rotation kept to the verdict overshoots the next contact (e22
  // seats the tip: g11 ~0.45 s after its trigger). Measured with `pmon simulate --chain` and
  // `pmon demo` (docs/demo.md).
  double keep_rotation_s = 0.35;
  // (Early verdicts and transfer events: see act_on_provisional below.)
  // Each primitive's twist ramps up linearly over this time, so that the change of command is no
  // force step the detector would take for an event.
  double ramp_s = 0.0;
  // Before every primitive but the first, a transfer (pmon/geometry/transfer.h): a slow compliant
  // pose servo of the measured workpiece pose (the batches' x, y, theta) to the primitive's start
  // pose, pressing into the believed state's contacts, then a hold there (transfer.hold_s) — so
  // that each primitive starts where its training examples start, and the detector's ΔT history
  // holds the quiet, loaded contact when the primitive begins. Triggers during a transfer are
  // counted and their verdicts ignored (no commanded event); the hold lasts until `quiet_s` have
  // passed since the last such trigger, so the detector is armed (not in its hold-off) when the
  // primitive starts (unless transfer_events, below, acts on them). transfer.max_speed = 0 turns
  // transfers off (primitives chained as they end).
  geometry::TransferOptions transfer;
  double quiet_s =
      0.9;  // > hold-off (0.68 s at 340 samples) + ΔT/2: detector re-armed, history fresh
  // Early verdicts (docs/dec.md "Early verdicts"): act on a provisional verdict (a known event,
  // confidence ≥ min_confidence, not unknown) — decide at once and end the primitive as soon as
  // it has run `provisional_motion_s` after the trigger (a trigger often precedes the event
  // itself by up to ~0.35 s: e19, e14) — instead of waiting for the final verdict, which is then
  // awaited during the transfer; a final that contradicts it (another event, unknown or below
  // min_confidence) is re-checked: a safe hold, then the decision on the final.
  bool act_on_provisional = true;
  double provisional_motion_s = 0.4;
  // Listen during transfers: the final verdict of a trigger during a transfer that names a known
  // event leaving the believed state (confidence ≥ min_confidence, not unknown) — e.g. the part
  // slipping in the gripper — updates the belief and replans from the event's target, as a
  // mismatch does. Off (the default): such verdicts are counted and ignored (the transfer's servo
  // absorbs a slip). Off because it measured worse: `pmon demo --trials 3` with it on acted on 22
  // transfer "events" in 5 trials, nearly all on transfers whose contact state never changed (the
  // transfer's own motion, confidently taken for the next event), and no trial reached the goal
  // (docs/dec.md "Listening during transfers").
  bool transfer_events = false;
  int max_replans = 4;
  double min_confidence = 0.6;
  // A re-checked event (verdict and plan prior) is accepted at this posterior; < 0 (the default):
  // min_confidence. Apart from it, a higher min_confidence sends more verdicts to the re-check
  // without stopping on the ones the plan prior settles (docs/demo.md).
  double recheck_min_confidence = -1.0;
  double event_timeout_factor = 1.5;
  double trial_deadline_s = 120.0;  // the Monitor stream's deadline
};

// INVALID_ARGUMENT naming the first bad field ("ControllerOptions.chunk_samples = 0. Violated
// constraint: 1..500"). `need_addresses`: the gRPC controller needs both addresses; a controller
// over injected links does not.
absl::Status ValidateOptions(const ControllerOptions& options, bool need_addresses = true);

}  // namespace pmon::dec
