#pragma once
// The event detector of Hovland & McCarragher §4.4 (eqs. 16–17):
//   H_x(t) = (F_x(t) − F_x(t − ΔT)) / ΔT,  H_y likewise,
//   an event is declared when H_x² + H_y² ≥ ΔF².
// ΔT is a filter parameter (the paper: 1/3 s, cut-off π/ΔT rad/s); ΔF² is calibrated from a record
// of sliding along a surface as mean + 3σ of H_x² + H_y², so that friction does not trigger.
// With `force_norm` the detector watches the force norm instead of two channels:
//   H(t) = (‖F(t)‖ − ‖F(t − ΔT)‖) / ΔT,  ‖F‖ = √(fx² + fy² + fz²) over the axes the sample has
//   (a NaN axis is left out), an event when H² ≥ ΔF²;
// it sees a contact made or lost whatever its direction, and ignores a force that only turns.
//
// After a trigger the detector holds off for `holdoff_samples` (the event window fills meanwhile:
// one event → one window → one verdict). With `rearm_below` it triggers again only after H has
// been below ΔF at least once since the last trigger (a rising edge), so that a force still
// changing when the hold-off ends — the same event's long transient, a transfer's ramp — is not
// taken for a new event; by default (the paper) any sample past the hold-off at or above ΔF is.
//
// Two inputs the controller has and the force does not (both optional, both off by default):
//  - NotifyMotionStart(): the controller commands a new motion. For `motion_blank_samples` from
//    there no sample triggers (the commanded motion's own force transient — friction building
//    up, the arm accelerating — is not a contact change); H keeps being computed, so after the
//    blank H compares samples of the new motion with each other once the blank is ≥ ΔT.
//  - SetContactState(name): the contact state the monitor believes the cell is in (from the
//    DEC, or its own verdicts). With `delta_f_by_state` the threshold is that state's ΔF, and the
//    channels that state's when it names them (a state not listed, or no state set: `delta_f`,
//    channel_x, channel_y) — a separation or a landing out of one state steps the force far more
//    than a slide out of another, and some changes show only in an out-of-plane torque. The
//    detector keeps ΔT of history of all six axes, so a switch of channels needs no refill. Units: N and s; ΔF in N/s·s = N (H is N/s, ΔF is compared
// with H so its unit is N/s; the paper quotes it as "9.5 N" for ΔT = 1/3 s).
//
// Allocation: construction only. Not thread-safe (one detector per stream).

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "pmon/framework/signal.h"

namespace pmon {

struct DetectorConfig {
  double sample_rate_hz = 500.0;
  double delta_t_s = 1.0 / 3.0;  // ΔT
  double delta_f = 9.5;          // ΔF, compared with sqrt(H_x² + H_y²) (N/s)
  int holdoff_samples = 256;     // ignore triggers for this many samples after one
  int pretrigger_samples = 0;    // samples before the trigger a window should include
  int channel_x = kFx;
  int channel_y = kFy;
  bool force_norm = false;  // watch ‖(fx, fy, fz)‖ instead of channel_x, channel_y
  int motion_blank_samples = 0;  // no trigger for this long after NotifyMotionStart()
  bool rearm_below = false;      // a new trigger needs H below ΔF since the last one
  struct StateThreshold {
    std::string state;  // a contact state's name (TaskModel)
    double delta_f = 0;
    int channel_x = -1, channel_y = -1;  // −1: the config's channel_x, channel_y
  };
  std::vector<StateThreshold> delta_f_by_state;  // ΔF while in that state (SetContactState)
};

// Checks the rule table of pmon.v1.DetectorConfig (event_detector.cc): sample_rate_hz > 0,
// delta_t_s > 0 and at least half a sample period, delta_f > 0, holdoff_samples >= 0,
// pretrigger_samples >= 0, channels 0…5, motion_blank_samples >= 0, every per-state delta_f > 0
// and no state listed twice, per-state channels −1 or 0…5 and not with force_norm. INVALID_ARGUMENT "detector.<field> = <v>. Violated
// constraint: <rule>".
absl::Status ValidateDetectorConfig(const DetectorConfig& c);

struct Trigger {
  std::int64_t sample_index = 0;  // index of the triggering sample since construction/Reset
  std::int64_t stamp_ns = 0;
  double h2 = 0.0;                // H_x² + H_y² at the trigger
};

class EventDetector {
 public:
  // `config` must be valid (ValidateDetectorConfig).
  explicit EventDetector(const DetectorConfig& config);

  // Feeds one sample; returns the trigger if this sample declares an event. NaN samples are
  // skipped (they neither trigger nor enter the history); with force_norm, a sample is NaN when
  // fx, fy and fz all are.
  std::optional<Trigger> Push(const Sample& s);
  void Reset();
  // The controller commands a motion now (before the Push of its first sample): the next
  // motion_blank_samples samples do not trigger. A running hold-off is kept.
  void NotifyMotionStart() { blank_until_ = count_ + config_.motion_blank_samples; }
  // The threshold of contact state `state` from now on (delta_f_by_state; `delta_f` when the
  // state is not listed or empty). No allocation: a scan of the listed states.
  void SetContactState(std::string_view state);
  // Ends a running hold-off (the history is kept): the next sample may trigger.
  void ReleaseHoldoff() { holdoff_until_ = -1; }

  // ΔT in samples (rounded, at least 1).
  int lag_samples() const { return lag_; }
  const DetectorConfig& config() const { return config_; }
  // H_x² + H_y² (force_norm: H²) of the last pushed sample (0 until ΔT of history exists).
  double last_h2() const { return last_h2_; }

 private:
  DetectorConfig config_;
  int lag_;
  double threshold2_;
  int cx_, cy_;  // the channels watched now (force_norm: kNormSlot)
  // Rings of the last `lag_` values of the six axes and (force_norm) the force norm: slot
  // a·lag_ + i.
  std::vector<double> hist_;
  std::int64_t count_ = 0;               // valid samples pushed
  std::int64_t holdoff_until_ = -1;
  std::int64_t blank_until_ = 0;  // samples with count < this do not trigger
  bool armed_ = true;             // rearm_below: H was below ΔF since the last trigger
  double last_h2_ = 0.0;
};

// ΔF from a sliding record: mean + k·σ of H_x² + H_y² over the record (the paper: k = 3).
struct DetectorCalibration {
  double mean_h2 = 0.0;
  double sigma_h2 = 0.0;
  double delta_f2 = 0.0;  // mean + k·σ
  double delta_f = 0.0;   // sqrt(delta_f2)
  double max_h2 = 0.0;    // the largest value seen while sliding (should stay under delta_f2)
  std::int64_t samples = 0;
};

absl::StatusOr<DetectorCalibration> CalibrateDetector(std::span<const Sample> sliding,
                                                      const DetectorConfig& config,
                                                      double k_sigma = 3.0);

}  // namespace pmon
