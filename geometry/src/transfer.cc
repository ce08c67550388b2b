#include "pmon/geometry/transfer.h"

#include <algorithm>
#include <cmath>

namespace pmon::geometry {

Pose PrimitiveStartPose(const TaskModel& task, int event) {
  const auto& p = task.event(event).primitive();
  if (p.has_start_pose()) return {p.start_pose().x(), p.start_pose().y(), p.start_pose().theta()};
  const auto& ip = task.proto().initial_pose();
  return {ip.x(), ip.y(), ip.theta()};
}

Twist TransferTwist(const ContactMapper& mapper, const TaskModel& task, int state,
                    const Pose& now, const Pose& target, const TransferOptions& o) {
  double vx = o.gain * (target.x - now.x), vy = o.gain * (target.y - now.y);
  const double v = std::hypot(vx, vy);
  if (v > o.max_speed) vx *= o.max_speed / v, vy *= o.max_speed / v;
  const double w =
      std::clamp(o.gain * WrapAngle(target.theta - now.theta), -o.max_rate, o.max_rate);
  // Body-origin twist → grasp-point twist: v_g = v_o + ω × (R(θ)·grasp).
  const auto& g = task.proto().workpiece().grasp();
  Twist t = ShiftTwist({vx, vy, w}, Rotate({g.x(), g.y()}, now.theta));
  if (state >= 0) {
    const Vec2 d = PressDirection(mapper, task, state, now);
    t.vx += o.press * d.x;
    t.vy += o.press * d.y;
  }
  return t;
}

Twist PressTwist(const ContactMapper& mapper, const TaskModel& task, int state, const Pose& now,
                 const TransferOptions& o) {
  if (state < 0) return {};
  const Vec2 d = PressDirection(mapper, task, state, now);
  return {o.press * d.x, o.press * d.y, 0.0};
}

bool TransferArrived(const Pose& now, const Pose& target, const TransferOptions& o) {
  return std::hypot(target.x - now.x, target.y - now.y) < o.tolerance_m &&
         std::abs(WrapAngle(target.theta - now.theta)) < o.tolerance_rad;
}

}  // namespace pmon::geometry
