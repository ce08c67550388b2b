// The planar primitives against answers worked out by hand.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "pmon/geometry/contact_geometry.h"
#include "pmon/geometry/planar.h"

namespace pmon::geometry {
namespace {

constexpr double kTight = 1e-12;
constexpr double kPi = std::numbers::pi;

TEST(PlanarTest, RotateAndToTask) {
  const Vec2 r = Rotate({1.0, 0.0}, kPi / 2);
  EXPECT_NEAR(r.x, 0.0, kTight);
  EXPECT_NEAR(r.y, 1.0, kTight);
  // Body point (0.02, 0) of a body at (0.01, 0) turned by 90°: (0.01, 0.02).
  const Vec2 w = ToTask({0.01, 0.0, kPi / 2}, {0.02, 0.0});
  EXPECT_NEAR(w.x, 0.01, kTight);
  EXPECT_NEAR(w.y, 0.02, kTight);
  // 30°: (cos 30°, sin 30°) · 2 = (√3, 1).
  const Vec2 v = ToTask({0.0, 0.0, kPi / 6}, {2.0, 0.0});
  EXPECT_NEAR(v.x, std::sqrt(3.0), kTight);
  EXPECT_NEAR(v.y, 1.0, kTight);
}

TEST(PlanarTest, DotCrossNorm) {
  EXPECT_EQ(Dot({1, 2}, {3, 4}), 11.0);
  EXPECT_EQ(Cross({1, 0}, {0, 1}), 1.0);
  EXPECT_EQ(Cross({0, 1}, {1, 0}), -1.0);
  EXPECT_EQ(Norm({3, 4}), 5.0);
  EXPECT_EQ(Distance({1, 1}, {4, 5}), 5.0);
}

TEST(PlanarTest, WrapAngleIntoMinusPiPi) {
  EXPECT_NEAR(WrapAngle(3 * kPi / 2), -kPi / 2, kTight);
  EXPECT_NEAR(WrapAngle(-3 * kPi / 2), kPi / 2, kTight);
  EXPECT_NEAR(WrapAngle(0.1 + 4 * kPi), 0.1, 1e-12);
}

TEST(PlanarTest, ShiftTwistAddsOmegaCrossR) {
  // ω = 1 rad/s about a point; 0.1 m up from it the velocity is 0.1 m/s to the left.
  const Twist t = ShiftTwist({0.0, 0.0, 1.0}, {0.0, 0.1});
  EXPECT_NEAR(t.vx, -0.1, kTight);
  EXPECT_NEAR(t.vy, 0.0, kTight);
  EXPECT_EQ(t.wz, 1.0);
  // A translation is the same everywhere.
  const Twist u = ShiftTwist({0.3, -0.2, 0.0}, {5.0, 7.0});
  EXPECT_EQ(u.vx, 0.3);
  EXPECT_EQ(u.vy, -0.2);
}

TEST(PlanarTest, OutwardNormalOfACounterClockwiseSquare) {
  // Unit square CCW: (0,0) → (1,0) is the bottom, outward −y; (1,0) → (1,1) the right side, +x.
  const Vec2 bottom = OutwardNormal({0, 0}, {1, 0});
  EXPECT_NEAR(bottom.x, 0.0, kTight);
  EXPECT_NEAR(bottom.y, -1.0, kTight);
  const Vec2 right = OutwardNormal({1, 0}, {1, 1});
  EXPECT_NEAR(right.x, 1.0, kTight);
  EXPECT_NEAR(right.y, 0.0, kTight);
}

TEST(PlanarTest, SegmentDistanceInsideAndBeyondTheEnds) {
  EXPECT_NEAR(SegmentDistance({0.5, 2.0}, {0, 0}, {1, 0}), 2.0, kTight);  // over the middle
  EXPECT_NEAR(SegmentDistance({4.0, 4.0}, {0, 0}, {1, 0}), 5.0, kTight);  // beyond b: |(3, 4)|
  EXPECT_NEAR(SegmentDistance({-3.0, 4.0}, {0, 0}, {1, 0}), 5.0, kTight);  // before a
  EXPECT_NEAR(SegmentDistance({3.0, 4.0}, {0, 0}, {0, 0}), 5.0, kTight);   // degenerate
}

TEST(PlaceTest, WorkpieceVertexOnAFixtureSurface) {
  // Fixture surface from (1, 0) to (−1, 0) (the top of a block whose outline runs CCW: outward
  // +y). A workpiece vertex at body (0.5, 0), the body at (0, 0.25) turned by 90°: the vertex is
  // at (0, 0.75): gap 0.75, no overhang, force on the workpiece +y.
  ContactGeom c;
  c.workpiece_vertex = true;
  c.vertex = {0.5, 0.0};
  c.a = {1.0, 0.0};
  c.b = {-1.0, 0.0};
  c.outward = OutwardNormal(c.a, c.b);
  const PlacedContact p = Place(c, {0.0, 0.25, kPi / 2});
  EXPECT_NEAR(p.point.x, 0.0, kTight);
  EXPECT_NEAR(p.point.y, 0.75, kTight);
  EXPECT_NEAR(p.gap, 0.75, kTight);
  EXPECT_NEAR(p.overhang, 0.0, kTight);
  EXPECT_NEAR(p.normal.x, 0.0, kTight);
  EXPECT_NEAR(p.normal.y, 1.0, kTight);
  EXPECT_NEAR(p.tangent.x, -1.0, kTight);  // normal rotated +90°
  EXPECT_NEAR(p.tangent.y, 0.0, kTight);
  // Moved 1.5 m right the vertex lies 0.5 m beyond the surface's end (1, 0).
  EXPECT_NEAR(Place(c, {1.5, 0.25, kPi / 2}).overhang, 0.5, kTight);
}

TEST(PlaceTest, FixtureVertexOnAWorkpieceSurface) {
  // Workpiece side (0, 0) → (1, 0) in its body frame (outward −y: the body lies above it); a
  // fixture corner at (0.5, −0.1). The body at (0, 0, 0): the corner is 0.1 outside the side,
  // force on the workpiece = −outward = +y.
  ContactGeom c;
  c.workpiece_vertex = false;
  c.vertex = {0.5, -0.1};
  c.a = {0.0, 0.0};
  c.b = {1.0, 0.0};
  c.outward = OutwardNormal(c.a, c.b);
  const PlacedContact p = Place(c, {});
  EXPECT_NEAR(p.gap, 0.1, kTight);
  EXPECT_NEAR(p.normal.x, 0.0, kTight);
  EXPECT_NEAR(p.normal.y, 1.0, kTight);
  // Turned by 180° about its origin the side runs (0,0) → (−1,0), outward +y: the corner at
  // (0.5, −0.1) is now 0.1 inside (gap −0.1) and 0.5 beyond the end (0, 0).
  const PlacedContact q = Place(c, {0.0, 0.0, kPi});
  EXPECT_NEAR(q.gap, -0.1, kTight);
  EXPECT_NEAR(q.overhang, 0.5, kTight);
  EXPECT_NEAR(q.normal.y, -1.0, kTight);
}

}  // namespace
}  // namespace pmon::geometry
