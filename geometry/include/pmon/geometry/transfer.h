#pragma once
// The transfer: how a controller gets the workpiece from where one event left it to where the
// next event's motion primitive starts.
//
// The training examples of event e (sim/generator.h) start at e's `start_pose`, pressed into the
// source state's contacts for a hold. A controller that runs e1, e5, e8, … one after the other
// does not find the part there: the motion after one event's trigger carries it on. So before each
// primitive a controller makes a **transfer**: a slow compliant move of the workpiece, in its
// current contact state, to the primitive's start pose, pressing into that state's contacts, then
// a hold at the start pose. The transfer is a proportional pose servo on the measured workpiece
// pose plus the press; the cell's accommodation (v_c = v_cmd + A·W) keeps the contact force
// bounded where the straight-line servo path would cut into a corner (|v_n|/A: 5 mm/s → 10 N).
//
// Pure geometry (no physics), so that the DEC (services/dec) and the simulator's oracle run
// (sim/chain.h) use the same law.
//
// Frames and units (planar.h): poses of the workpiece body frame in the task frame (m, rad); the
// returned twist is of the grasp point (the point the arm commands), task frame, m/s and rad/s.
// Reentrant. TransferTwist allocates (PressDirection's world vertices): call it once per control
// period, not per physics step.
//
//   const geometry::Pose target = geometry::PrimitiveStartPose(task, event);
//   while (!geometry::TransferArrived(pose, target, options)) {
//     const geometry::Twist cmd = geometry::TransferTwist(mapper, task, state, pose, target, options);
//     … command `cmd` for one control period, read the new `pose` …
//   }

#include "pmon/framework/task_model.h"
#include "pmon/geometry/contact_map.h"
#include "pmon/geometry/planar.h"

namespace pmon::geometry {

struct TransferOptions {
  double gain = 4.0;            // 1/s: pose error → velocity of the body origin
  double max_speed = 0.01;      // m/s, of the body origin (slow: contact forces stay ≤ ~|v|/A)
  double max_rate = 0.3;        // rad/s
  double press = 0.008;         // m/s along the state's contact normals (the generator's hold)
  double tolerance_m = 3e-4;    // arrived: |position error| below this…
  double tolerance_rad = 5e-3;  // …and |angle error| below this
  double timeout_s = 6.0;       // a transfer that does not arrive is a failure
  double hold_s = 0.7;          // pressed, at the start pose, after arriving (generator hold_s)
};

// Twist at the grasp point (task frame) that moves the workpiece from `now` toward `target`
// (poses of its body frame), pressing into the contacts of `state` (PressDirection at `now`;
// `state` < 0: no press). The body origin's velocity is gain × the position error, saturated at
// max_speed; the rate gain × the wrapped angle error, saturated at max_rate.
Twist TransferTwist(const ContactMapper& mapper, const TaskModel& task, int state,
                    const Pose& now, const Pose& target, const TransferOptions& options);

// The twist of the hold at the start pose: press × PressDirection(state, now), no rotation.
Twist PressTwist(const ContactMapper& mapper, const TaskModel& task, int state, const Pose& now,
                 const TransferOptions& options);

// True when `now` is within the tolerances of `target`.
bool TransferArrived(const Pose& now, const Pose& target, const TransferOptions& options);

// The pose where event `event`'s primitive starts (its start_pose, else the task's initial pose).
Pose PrimitiveStartPose(const TaskModel& task, int event);

}  // namespace pmon::geometry
