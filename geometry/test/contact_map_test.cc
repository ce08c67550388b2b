// The task file's geometry: the contact map on hand-checked poses, the start poses, the contact
// geometry of the model-based monitors, and the transfer twist — on the real L-shaped task.
// (Moved here with the code from sim/test/sim_test.cc and plugins/energy/test/energy_test.cc.)
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "hand_poses.h"
#include "pmon/geometry/contact_geometry.h"
#include "pmon/geometry/contact_map.h"
#include "pmon/geometry/transfer.h"

namespace pmon::geometry {
namespace {

using testing::HandPoses;
using testing::Keys;

constexpr double kTight = 1e-9;  // exact arithmetic on constructed data: rounding only

const TaskModel& Task() {
  static const TaskModel* t = [] {
    auto m = TaskModel::FromTextFile(std::string(PMON_SOURCE_DIR) +
                                     "/tasks/l_shape_planar.textproto");
    EXPECT_TRUE(m.ok()) << m.status();
    return new TaskModel(*m);
  }();
  return *t;
}

TEST(ContactMapperTest, ConstructedPosesGiveTheirContacts) {
  auto m = ContactMapper::FromTask(Task());
  ASSERT_TRUE(m.ok()) << m.status();
  for (const auto& h : HandPoses()) {
    EXPECT_EQ(m->FromPose(h.pose), h.contacts) << h.state;
    EXPECT_EQ(Task().StateWithContacts(h.contacts), Task().StateIndex(h.state)) << h.state;
  }
}

TEST(ContactMapperTest, EveryStartPoseIsInItsSourceState) {
  auto m = ContactMapper::FromTask(Task());
  ASSERT_TRUE(m.ok());
  for (int k = 0; k < Task().num_events(); ++k) {
    const auto& sp = Task().event(k).primitive().start_pose();
    const auto keys = m->FromPose({sp.x(), sp.y(), sp.theta()});
    EXPECT_EQ(Task().StateWithContacts(keys), Task().event_from(k)) << Task().event(k).name();
  }
}

TEST(ContactMapperTest, MapsContactPointsToPairsAndCountsStrayPoints) {
  auto m = ContactMapper::FromTask(Task());
  ASSERT_TRUE(m.ok());
  // Tip flat, bridging K1: MuJoCo's box–box contacts sit at P1 and at K1.
  const Pose bridging{-0.008, 0.0, 0.0};
  int unmapped = -1;
  EXPECT_EQ(m->Map({{-0.008, 0.0}, {0.0, 0.0}}, bridging, &unmapped),
            Keys({"K1/tip", "P1/top_left"}));
  EXPECT_EQ(unmapped, 0);
  // A point 5 mm from every vertex maps to nothing.
  EXPECT_TRUE(m->Map({{-0.08, 0.0}}, bridging, &unmapped).empty());
  EXPECT_EQ(unmapped, 1);
  // Vertex–vertex (P2 exactly at K1): the nearest pair wins, one key per point.
  EXPECT_EQ(m->Map({{0.0, 0.0}}, {-0.02, 0.0, 0.0}).size(), 1u);
}

TEST(ContactMapperTest, PressDirectionIsTheUnitSumOfTheContactNormals) {
  auto m = ContactMapper::FromTask(Task());
  ASSERT_TRUE(m.ok());
  // g3: flat on the top (two contacts on one horizontal surface): straight down.
  const Vec2 g3 = PressDirection(*m, Task(), Task().StateIndex("g3"), {-0.06, 0.0, 0.0});
  EXPECT_NEAR(g3.x, 0.0, kTight);
  EXPECT_NEAR(g3.y, -1.0, kTight);
  // g1: free space: no press.
  const Vec2 g1 = PressDirection(*m, Task(), Task().StateIndex("g1"), {-0.05, 0.02, 0.0});
  EXPECT_EQ(g1.x, 0.0);
  EXPECT_EQ(g1.y, 0.0);
}

TEST(ContactGeometry, PlacesTheTaskFilesContacts) {
  const TaskModel& task = Task();
  auto g = TaskGeometry::FromTask(task, {0.01, 0.1381});
  ASSERT_TRUE(g.ok()) << g.status();
  // g2: P2 on top_left, at e4's start pose (x −0.029775, y 0.002989, θ −0.15): P2 lands on
  // (−0.01, 0): on the surface, normal +y (the top pushes the workpiece up).
  const int g2 = task.StateIndex("g2");
  ASSERT_EQ(g->contacts(g2).size(), 1u);
  const PlacedContact p = Place(g->contacts(g2)[0], {-0.029775, 0.002989, -0.15});
  EXPECT_NEAR(p.point.x, -0.029775 + 0.02 * std::cos(-0.15), kTight);
  EXPECT_NEAR(p.gap, 0.002989 + 0.02 * std::sin(-0.15), kTight);
  EXPECT_NEAR(p.normal.x, 0.0, kTight);
  EXPECT_NEAR(p.normal.y, 1.0, kTight);
  EXPECT_NEAR(p.overhang, 0.0, kTight);
  // g6: K1 on the workpiece's tip: the force on the workpiece is −(tip's outward normal) = the
  // body's +y rotated by θ.
  const int g6 = task.StateIndex("g6");
  const PlacedContact k = Place(g->contacts(g6)[0], {-0.00791, 0.001196, -0.15});
  EXPECT_NEAR(k.normal.x, -std::sin(-0.15), kTight);
  EXPECT_NEAR(k.normal.y, std::cos(-0.15), kTight);
  EXPECT_NEAR(k.point.x, 0.0, kTight);
}

TEST(TransferTest, TransferTwistPointsAtTheTargetAndPresses) {
  const TaskModel& task = Task();
  auto mapper = ContactMapper::FromTask(task);
  ASSERT_TRUE(mapper.ok());
  TransferOptions o;
  const Pose now{-0.03, 0.0, 0.0}, target{-0.02, 0.0, 0.0};
  // Free space (g1): pure servo, saturated at max_speed along +x, no rotation.
  const Twist free = TransferTwist(*mapper, task, task.StateIndex("g1"), now, target, o);
  EXPECT_NEAR(free.vx, o.max_speed, 1e-12);
  EXPECT_NEAR(free.vy, 0.0, 1e-12);
  EXPECT_NEAR(free.wz, 0.0, 1e-12);
  // Flat on the top (g3): the same plus the press, straight down.
  const Twist g3 = TransferTwist(*mapper, task, task.StateIndex("g3"), now, target, o);
  EXPECT_NEAR(g3.vx, o.max_speed, 1e-12);
  EXPECT_NEAR(g3.vy, -o.press, 1e-12);
  EXPECT_TRUE(TransferArrived(target, target, o));
  EXPECT_FALSE(TransferArrived(now, target, o));
  // The hold presses only.
  const Twist hold = PressTwist(*mapper, task, task.StateIndex("g3"), now, o);
  EXPECT_NEAR(hold.vx, 0.0, 1e-12);
  EXPECT_NEAR(hold.vy, -o.press, 1e-12);
  EXPECT_EQ(hold.wz, 0.0);
}

TEST(TransferTest, RotationMovesTheGraspPointOnItsCircle) {
  // A pure rotation error below saturation: ω = gain · Δθ; the grasp point (body frame g, from the
  // task file) moves at ω × R(θ)g while the body origin stays: v = (−ω g_y, ω g_x) at θ = 0.
  const TaskModel& task = Task();
  auto mapper = ContactMapper::FromTask(task);
  ASSERT_TRUE(mapper.ok());
  TransferOptions o;
  const double dth = 0.05;  // 4 · 0.05 = 0.2 rad/s < max_rate 0.3
  const Twist t = TransferTwist(*mapper, task, -1, {0.0, 0.05, 0.0}, {0.0, 0.05, dth}, o);
  const auto& g = task.proto().workpiece().grasp();
  EXPECT_NEAR(t.wz, o.gain * dth, 1e-12);
  EXPECT_NEAR(t.vx, -o.gain * dth * g.y(), 1e-12);
  EXPECT_NEAR(t.vy, o.gain * dth * g.x(), 1e-12);
  // Saturated: a large error is clamped at max_rate.
  EXPECT_NEAR(TransferTwist(*mapper, task, -1, {}, {0.0, 0.0, 1.0}, o).wz, o.max_rate, 1e-12);
}

TEST(TransferTest, StartPoseIsTheEventsPrimitiveStartPose) {
  const TaskModel& task = Task();
  const int e1 = task.EventIndex("e1");
  const auto& sp = task.event(e1).primitive().start_pose();
  const Pose p = PrimitiveStartPose(task, e1);
  EXPECT_EQ(p.x, sp.x());
  EXPECT_EQ(p.y, sp.y());
  EXPECT_EQ(p.theta, sp.theta());
}

}  // namespace
}  // namespace pmon::geometry
