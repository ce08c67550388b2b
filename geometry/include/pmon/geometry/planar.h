#pragma once
// Planar rigid-body types of pmon: one point/vector, one pose and one twist, shared by the
// simulated cell (sim/), the Scorbot driver (services/scorbot), the discrete event controller
// (services/dec) and the model-based monitors (plugins/energy, plugins/qualitative).
//
// Frames and units (SI): the task frame of the task file (tasks/*.textproto), x right, y up, z out
// of the plane, metres and radians; angles counter-clockwise. A Pose is the pose of a body frame
// (the workpiece's, whose origin is the task file's workpiece vertex frame) in the task frame:
// position (x, y) in m, orientation theta in rad. A Twist is a planar velocity, (vx, vy) in m/s of
// a named point (see each use: the grasp point for commands, the body origin in the energy
// monitor) and wz in rad/s, expressed in the task frame.
//
// Everything here is inline, allocation-free and reentrant.
//
//   const geometry::Pose p{0.01, 0.0, std::numbers::pi / 2};
//   const geometry::Vec2 w = geometry::ToTask(p, {0.02, 0.0});  // (0.01, 0.02)
//   const geometry::Twist t = geometry::ShiftTwist({0, 0, 1}, {0.0, 0.1});  // (−0.1, 0, 1)

#include <algorithm>
#include <cmath>
#include <numbers>

namespace pmon::geometry {

// A point or a free vector in the plane, m (or m/s, N: the frame and unit are the user's).
struct Vec2 {
  double x = 0, y = 0;
};

// Pose of a body frame in the task frame: m, m, rad.
struct Pose {
  double x = 0, y = 0, theta = 0;
};

// Planar twist, task frame: m/s, m/s, rad/s.
struct Twist {
  double vx = 0, vy = 0, wz = 0;
};

inline double Dot(Vec2 a, Vec2 b) { return a.x * b.x + a.y * b.y; }
inline double Cross(Vec2 a, Vec2 b) { return a.x * b.y - a.y * b.x; }  // z of a × b
inline double Norm(Vec2 a) { return std::hypot(a.x, a.y); }
inline double Distance(Vec2 a, Vec2 b) { return std::hypot(a.x - b.x, a.y - b.y); }
// v rotated by the angle whose cosine and sine are c and s.
inline Vec2 Rotate(Vec2 v, double c, double s) { return {c * v.x - s * v.y, s * v.x + c * v.y}; }
inline Vec2 Rotate(Vec2 v, double angle) { return Rotate(v, std::cos(angle), std::sin(angle)); }

// A body-frame point of the body at `p`, in the task frame.
inline Vec2 ToTask(const Pose& p, Vec2 body) {
  const Vec2 r = Rotate(body, p.theta);
  return {p.x + r.x, p.y + r.y};
}

// The angle a brought into (−π, π].
inline double WrapAngle(double a) { return std::remainder(a, 2.0 * std::numbers::pi); }

// The twist of a rigid body, given at one point, moved to a point `r` away (task frame, m):
// v' = v + ω × r, ω unchanged.
inline Twist ShiftTwist(const Twist& t, Vec2 r) {
  return {t.vx - t.wz * r.y, t.vy + t.wz * r.x, t.wz};
}

// Outward unit normal of the side a → b of a counter-clockwise outline: on the right of a → b.
// Undefined (NaN) for a == b.
inline Vec2 OutwardNormal(Vec2 a, Vec2 b) {
  const double dx = b.x - a.x, dy = b.y - a.y, l = std::hypot(dx, dy);
  return {dy / l, -dx / l};
}

// Distance from p to the segment ab, m (to a when a == b).
inline double SegmentDistance(Vec2 p, Vec2 a, Vec2 b) {
  const double dx = b.x - a.x, dy = b.y - a.y;
  const double l2 = dx * dx + dy * dy;
  double t = l2 > 0 ? ((p.x - a.x) * dx + (p.y - a.y) * dy) / l2 : 0.0;
  t = std::clamp(t, 0.0, 1.0);
  return std::hypot(p.x - (a.x + t * dx), p.y - (a.y + t * dy));
}

}  // namespace pmon::geometry
