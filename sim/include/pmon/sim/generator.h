#pragma once
// Labelled event datasets from the simulated cell.
//
// Each example of event e (source state s → target t, primitive p):
//   1. scenario parameters drawn from the example's own seed (seed, event, index, attempt), so a
//      dataset does not depend on the number of threads: approach angle = ±nominal (alternating
//      by example index, the paper's two angles) + uniform jitter — the commanded translation of
//      the primitive is rotated by it —, speed scale, friction, contact stiffness scale, noise;
//   2. scripted reset: the arm puts the workpiece at p.start_pose (a pose in s); the labelled state
//      there must be s, else the attempt is dropped ("reset");
//   2b. hold: for hold_s the cell presses into the source state's contacts (twist = press × the
//      unit sum of the contact normals, zero in free space), so the record before the onset shows
//      the loaded contact (and separations do not happen at the first instant);
//   3. the primitive's twist (rotated, scaled) is held until the labeller reports an event. If it
//      is e → kept; another event ("wrong"), an unknown contact set for > kUnknownLimitS
//      ("unknown"), no event before p.timeout_s ("timeout"), or an onset earlier than the
//      pre-onset window ("early") → dropped and retried with the next attempt seed;
//   3b. with a physical fault (GeneratorOptions.fault, physical_fault.h) the reset's state is not
//      checked and hold events are ignored (the fault may change the contacts), and the onset is
//      the first of: any labelled event, the first touch of the unmodelled obstacle (collision),
//      an unknown contact set lasting kUnknownLimitS (its start); "timeout" otherwise. The example
//      keeps the planned event and source state and records the fault (EventExample.fault);
//   4. the F/T stream (500 Hz) from pre_s before to post_s after the onset sample is stored, with
//      the workpiece pose/twist, onset_index, from/to and the scenario (record_hold: from the
//      reset on); motion_start_index marks the primitive's first sample when the record holds it.
// Retries are counted per event and reason in GenerationReport.
//
// Threading: examples run on `threads` worker threads, each with its own Cell (own mjModel and
// mjData); results are placed by example index, so the output is identical for any thread count.

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "pmon/framework/dataset.h"
#include "pmon/framework/task_model.h"
#include "pmon/sim/cell.h"

namespace pmon::sim {

inline constexpr double kUnknownLimitS = 0.1;  // an unknown contact set lasting 100 ms is no
                                               // transient: the attempt went astray

struct Range {
  double lo = 1, hi = 1;
};

// Per-attempt magnitudes of the physical faults (drawn uniformly into ScenarioParameters.extra).
struct FaultRanges {
  Range jam_friction = {0.9, 1.3};          // nominal 0.25…0.35
  Range misgrasp_angle_rad = {0.03, 0.06};  // sign alternates with the example index
  Range misgrasp_offset_m = {-0.003, 0.003};
  Range slip_force_n = {3.0, 6.0};  // the hold presses with ≈ 16 N: the grip gives way
  Range slip_torque_nm = {0.03, 0.08};
  Range obstacle_gap_m = {0.001, 0.004};
};

struct GeneratorOptions {
  int examples_per_event = 20;
  std::uint64_t seed = 1;
  std::vector<int> events;           // event indices to generate; empty = all
  double approach_angle_rad = 0.08;  // the two nominal angles are ±this
  double angle_jitter_rad = 0.02;    // uniform ± on top
  Range speed = {0.85, 1.15};        // scale of the primitive's twist
  Range friction = {0.25, 0.35};     // Coulomb coefficient
  Range stiffness = {0.7, 1.4};      // contact stiffness scale
  double noise_scale = 1.0;          // sensor noise multiplier
  double pre_s = 0.6;                // recorded before the onset (≥ 0.5 s)
  double post_s = 0.7;               // recorded after the onset (≥ 256 samples at 500 Hz)
  double hold_s = 0.7;               // settle in the source state before the primitive starts
  // true: the record starts at the reset (the whole hold, then the primitive), not pre_s before
  // the onset — what an on-line detector has seen when the primitive starts; motion_start_index
  // marks the primitive's first sample. pre_s stays the minimum before the onset.
  bool record_hold = false;
  double press = 0.008;              // m/s along the summed contact normals while holding
  int max_attempts = 12;             // per example
  int threads = 2;
  CellOptions cell;
  PhysicalFault fault = PhysicalFault::kNone;  // built into every cell (overrides cell.fault)
  FaultRanges fault_ranges;
  // Called from worker threads (serialised) after each finished example: done, total.
  std::function<void(int, int)> progress;
};

struct EventReport {
  int examples = 0;
  int attempts = 0;
  std::map<std::string, int> dropped;  // reason → count ("wrong:g4", "timeout", …)
};

struct GenerationReport {
  std::vector<EventReport> per_event;  // indexed by event
  double simulated_s = 0.0;            // physics time simulated, all attempts
  double wall_s = 0.0;
  double cpu_s = 0.0;       // summed over threads (thread CPU time)
  int failed_examples = 0;  // examples that found no good attempt in max_attempts
};

// Runs one attempt of event `event` with `params`; on success returns the example (id unset).
// `reason` names the failure otherwise. `simulated_s` adds the physics time spent.
absl::StatusOr<pmon::v1::EventExample> RunExample(Cell& cell, int event,
                                                  const pmon::v1::ScenarioParameters& params,
                                                  const GeneratorOptions& options,
                                                  std::string* reason, double* simulated_s);

// Draws the scenario of example `index`, attempt `attempt` of `event`.
pmon::v1::ScenarioParameters DrawScenario(const GeneratorOptions& options, int event, int index,
                                          int attempt);

absl::StatusOr<Dataset> GenerateDataset(const TaskModel& task, const GeneratorOptions& options,
                                        GenerationReport* report = nullptr);

// A long record of sliding along a surface (for the detector's calibration): the workpiece is
// reset at event `event`'s start pose (default: the first event whose source state has two
// contacts on one surface — e8 of the L-shaped task) and slid along −x at `speed` m/s, pressing
// with `press` m/s into the surface (the accommodation turns it into ≈ press/A N of normal force).
// Samples during which the labelled state left the source state are an error (FAILED_PRECONDITION).
struct SlidingOptions {
  double duration_s = 5.0;
  double speed = 0.02;   // m/s along −x (5 s: 100 mm of the top), the primitives' sliding speed
  double press = 0.012;  // m/s into the surface (→ press/A N of normal force)
  std::uint64_t seed = 7;
  double friction = 0.0;  // 0: the task's
  double noise_scale = 1.0;
  int event = -1;
  CellOptions cell;
};
absl::StatusOr<SignalRecord> RecordSliding(const TaskModel& task, const SlidingOptions& options);

}  // namespace pmon::sim
