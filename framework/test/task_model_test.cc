#include "pmon/framework/task_model.h"

#include <gtest/gtest.h>

namespace pmon {
namespace {

const std::string kTaskFile = std::string(PMON_SOURCE_DIR) + "/tasks/l_shape_planar.textproto";

TEST(TaskModelTest, LShapeHasThePapersNetwork) {
  auto m = TaskModel::FromTextFile(kTaskFile);
  ASSERT_TRUE(m.ok()) << m.status();
  ASSERT_EQ(m->num_states(), 11);
  ASSERT_EQ(m->num_events(), 25);
  // Table 2, e1 … e25 in order (DESIGN §3).
  const int table2[25][2] = {{1, 2}, {1, 3},  {1, 6},  {2, 1},  {2, 3},  {3, 1}, {3, 2},
                             {3, 4}, {4, 3},  {4, 5},  {4, 6},  {5, 3},  {5, 4}, {5, 7},
                             {6, 1}, {6, 4},  {7, 5},  {7, 8},  {7, 9},  {8, 7}, {9, 7},
                             {9, 10}, {10, 9}, {10, 11}, {11, 10}};
  for (int k = 0; k < 25; ++k) {
    EXPECT_EQ(m->event(k).name(), "e" + std::to_string(k + 1));
    EXPECT_EQ(m->event_from(k), table2[k][0] - 1) << "e" << k + 1;
    EXPECT_EQ(m->event_to(k), table2[k][1] - 1) << "e" << k + 1;
  }
  // Admissible events of γ7 are e17, e18, e19.
  const auto adm = m->Admissible(6);
  ASSERT_EQ(adm.size(), 3u);
  EXPECT_EQ(adm[0], 16);
  EXPECT_EQ(adm[2], 18);
  // The demonstrated run e1 → e5 → e8 → e10 → e14 → e19 → e22 ends in γ10.
  const std::vector<int> want = {0, 4, 7, 9, 13, 18, 21};
  EXPECT_EQ(std::vector<int>(m->trajectory().begin(), m->trajectory().end()), want);
  EXPECT_EQ(m->goal_state(), 9);
}

TEST(TaskModelTest, ShortestPathAndContacts) {
  auto m = TaskModel::FromTextFile(kTaskFile);
  ASSERT_TRUE(m.ok());
  // γ1 → γ10 in the fewest events is 6 (γ1 →e2 γ3 →e8 γ4 … or γ1 →e3 γ6 →e16 γ4 …); ties go
  // to the event earlier in the file: e2 e8 e10 e14 e19 e22.
  auto p = m->ShortestPath(0, 9);
  ASSERT_TRUE(p.ok());
  EXPECT_EQ(*p, (std::vector<int>{1, 7, 9, 13, 18, 21}));
  EXPECT_TRUE(m->ShortestPath(3, 3)->empty());
  // γ8 only leads back to γ7.
  EXPECT_EQ(m->ShortestPath(7, 6)->size(), 1u);
  for (int s = 0; s < m->num_states(); ++s) {
    const auto keys = m->ContactKeys(s);
    EXPECT_EQ(m->StateWithContacts(keys), s);
  }
}

// A minimal valid task to break one field at a time.
std::string Mini(const std::string& extra_states = "", const std::string& events =
                     R"(events { name: "a" from: "s1" to: "s2" })",
                 const std::string& goal = "s2", const std::string& contact_edge = "W1") {
  return R"(
name: "mini"
workpiece { name: "w" vertices { name: "W1" p { x: 0 y: 0 } } vertices { name: "W2" p { x: 1 y: 0 } }
            vertices { name: "W3" p { x: 0 y: 1 } } surfaces { name: "wb" from: "W1" to: "W2" } }
fixture { name: "f" vertices { name: "F1" p { x: 0 y: -2 } } vertices { name: "F2" p { x: 1 y: -2 } }
          vertices { name: "F3" p { x: 0 y: -1 } } surfaces { name: "floor" from: "F2" to: "F3" } }
states { name: "s1" }
states { name: "s2" contacts { edge: ")" + contact_edge + R"(" surface: "floor" } }
)" + extra_states + events + R"(
initial_state: "s1"
goal_state: ")" + goal + "\"\n";
}

TEST(TaskModelTest, MiniIsValid) {
  auto m = TaskModel::FromText(Mini());
  ASSERT_TRUE(m.ok()) << m.status();
}

void ExpectError(const std::string& text, const std::string& fragment) {
  auto m = TaskModel::FromText(text);
  ASSERT_FALSE(m.ok()) << "expected an error containing: " << fragment;
  EXPECT_EQ(m.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(m.status().message().find(fragment), std::string::npos) << m.status().message();
}

TEST(TaskModelTest, ErrorsNameTheProblem) {
  ExpectError(Mini("", R"(events { name: "a" from: "s1" to: "s9" })"), "unknown state 's9'");
  ExpectError(Mini("", R"(events { name: "a" from: "s1" to: "s2" }
                          events { name: "a" from: "s2" to: "s1" })"),
              "duplicate event 'a'");
  ExpectError(Mini("", R"(events { name: "a" from: "s1" to: "s2" }
                          events { name: "b" from: "s1" to: "s2" })"),
              "duplicate event 'b'");
  ExpectError(Mini(R"(states { name: "s3" contacts { edge: "W2" surface: "floor" } })",
                   R"(events { name: "a" from: "s1" to: "s2" })", "s3"),
              "goal unreachable");
  ExpectError(Mini("", R"(events { name: "a" from: "s1" to: "s2" })", "s2", "W7"),
              "missing edge 'W7'");
  ExpectError("name: \"x\" states { name: ", "parse error: line 1");
}

// Issue 17: the numbers of a task are checked too (pmon task check used to accept these).
TEST(TaskModelTest, NumbersAreFiniteAndNonNegativeWhereTheyMustBe) {
  ExpectError(Mini("", R"(events { name: "a" from: "s1" to: "s2" primitive { vx: nan } })"),
              "event 'a'.primitive.vx = nan. Violated constraint: finite");
  ExpectError(Mini("", R"(events { name: "a" from: "s1" to: "s2" primitive { wz: -inf } })"),
              "event 'a'.primitive.wz = -inf. Violated constraint: finite");
  ExpectError(Mini("", R"(events { name: "a" from: "s1" to: "s2" primitive { timeout_s: -1 } })"),
              "event 'a'.primitive.timeout_s = -1. Violated constraint: finite and >= 0");
  ExpectError(Mini("", R"(events { name: "a" from: "s1" to: "s2" primitive { kp: -5 } })"),
              "event 'a'.primitive.kp = -5. Violated constraint: finite and >= 0");
  std::string text = Mini();
  text.replace(text.find("workpiece { name: \"w\""), 21, "workpiece { name: \"w\" mass_kg: -0.5");
  ExpectError(text, "workpiece.mass_kg = -0.5. Violated constraint: finite and >= 0 (kg)");
  text = Mini();
  text.replace(text.find("p { x: 1 y: 0 }"), 15, "p { x: 1 y: nan }");
  ExpectError(text, "workpiece.vertex 'W2'.p.y = nan. Violated constraint: finite");
  ExpectError(Mini() + "initial_pose { theta: inf }",
              "task.initial_pose.theta = inf. Violated constraint: finite");
  ExpectError(Mini() + "friction: -0.1", "task.friction = -0.1. Violated constraint: finite and");
  // The code, for the bad-input table (ExpectError checks it too).
  EXPECT_EQ(TaskModel::FromText(Mini() + "friction: nan").status().code(),
            absl::StatusCode::kInvalidArgument);
  // The shipped tasks stay valid.
  EXPECT_TRUE(TaskModel::FromTextFile(kTaskFile).ok());
  EXPECT_TRUE(
      TaskModel::FromTextFile(std::string(PMON_SOURCE_DIR) + "/tasks/uci_lp1.textproto").ok());
}

}  // namespace
}  // namespace pmon
