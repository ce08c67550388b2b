// Physical faults (physical_fault.h): each one changes the contact physics of a run measurably
// against the nominal run of the same scenario (same seed: same sensor noise, bias and ripple, so
// every difference is the fault's), and is labelled in the example.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "pmon/framework/dataset.h"
#include "pmon/sim/generator.h"
#include "pmon/sim/physical_fault.h"

namespace pmon::sim {
namespace {

// A fault must move the wrench by more than this somewhere in the record (N): 12× the sensor's
// noise σ (0.08 N), so that no noise draw can pass for it (the noise draws are equal anyway).
constexpr double kMinForceChangeN = 1.0;

const std::string kTaskFile = std::string(PMON_SOURCE_DIR) + "/tasks/l_shape_planar.textproto";

struct Attempt {
  pmon::v1::EventExample ex;
  std::string reason;
};

// The first attempt (same scenario for both) at which both the nominal and the faulty run of
// `event` give an example; the records start at the reset (record_hold) so they align.
bool RunPair(const TaskModel& task, PhysicalFault fault, int event, Attempt* nominal,
             Attempt* faulty) {
  GeneratorOptions o;
  o.record_hold = true;
  o.fault = fault;
  CellOptions fo;
  fo.fault = fault;
  auto cn = Cell::Create(task, DrawScenario(o, event, 0, 0));
  auto cf = Cell::Create(task, DrawScenario(o, event, 0, 0), fo);
  EXPECT_TRUE(cn.ok() && cf.ok());
  for (int attempt = 0; attempt < 6; ++attempt) {
    const auto params = DrawScenario(o, event, 0, attempt);
    double sim_s = 0;
    nominal->reason.clear();
    faulty->reason.clear();
    auto n = RunExample(**cn, event, params, o, &nominal->reason, &sim_s);
    auto f = RunExample(**cf, event, params, o, &faulty->reason, &sim_s);
    if (n.ok() && f.ok()) {
      nominal->ex = *n;
      faulty->ex = *f;
      return true;
    }
  }
  return false;
}

double MaxForceChange(const pmon::v1::EventExample& a, const pmon::v1::EventExample& b) {
  const auto sa = ToSamples(a.samples()), sb = ToSamples(b.samples());
  double worst = 0;
  for (std::size_t i = 0; i < std::min(sa.size(), sb.size()); ++i) {
    worst = std::max(worst, std::hypot(sa[i].wrench[kFx] - sb[i].wrench[kFx],
                                       sa[i].wrench[kFy] - sb[i].wrench[kFy]));
  }
  return worst;
}

class PhysicalFaultTest : public ::testing::TestWithParam<PhysicalFault> {};

TEST_P(PhysicalFaultTest, ChangesTheContactPhysicsAndIsLabelled) {
  const PhysicalFault fault = GetParam();
  const auto task = TaskModel::FromTextFile(kTaskFile);
  ASSERT_TRUE(task.ok()) << task.status();
  const int e8 = task->EventIndex("e8");  // g3 → g4: slide right over the corner K1
  Attempt nominal, faulty;
  ASSERT_TRUE(RunPair(*task, fault, e8, &nominal, &faulty))
      << "no attempt gave both runs: nominal '" << nominal.reason << "', faulty '" << faulty.reason
      << "'";
  EXPECT_EQ(nominal.ex.fault(), "");
  EXPECT_EQ(faulty.ex.fault(), PhysicalFaultName(fault));
  EXPECT_EQ(faulty.ex.event(), "e8");
  EXPECT_EQ(faulty.ex.from_state(), "g3");
  EXPECT_GT(MaxForceChange(nominal.ex, faulty.ex), kMinForceChangeN);
  // The magnitudes are recorded in the example's scenario.
  const auto& x = faulty.ex.scenario().extra();
  switch (fault) {
    case PhysicalFault::kJam: EXPECT_GT(x.at(kJamFriction), 0.8); break;
    case PhysicalFault::kMisgrasp: EXPECT_GT(std::abs(x.at(kMisgraspAngle)), 0.02); break;
    case PhysicalFault::kSlip: EXPECT_GT(x.at(kSlipForce), 0.0); break;
    case PhysicalFault::kCollision:
      EXPECT_GT(x.at(kObstacleGap), 0.0);
      // The obstacle is no state of the task: the impact is the onset, with no labelled state.
      EXPECT_EQ(faulty.ex.to_state(), "");
      break;
    case PhysicalFault::kNone: break;
  }
}

INSTANTIATE_TEST_SUITE_P(Kinds, PhysicalFaultTest,
                         ::testing::Values(PhysicalFault::kJam, PhysicalFault::kMisgrasp,
                                           PhysicalFault::kSlip, PhysicalFault::kCollision),
                         [](const auto& info) { return std::string(PhysicalFaultName(info.param)); });

TEST(PhysicalFaultNames, ParseRoundTripAndErrors) {
  for (auto f : {PhysicalFault::kNone, PhysicalFault::kJam, PhysicalFault::kMisgrasp,
                 PhysicalFault::kSlip, PhysicalFault::kCollision}) {
    auto p = ParsePhysicalFault(PhysicalFaultName(f));
    ASSERT_TRUE(p.ok());
    EXPECT_EQ(*p, f);
  }
  auto bad = ParsePhysicalFault("wear");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("jam, misgrasp, slip, collision"), std::string::npos);
}

TEST(PhysicalFaultNames, ObstacleNeedsACollisionCell) {
  const auto task = TaskModel::FromTextFile(kTaskFile);
  ASSERT_TRUE(task.ok()) << task.status();
  pmon::v1::ScenarioParameters p;
  p.set_seed(1);
  auto cell = Cell::Create(*task, p);
  ASSERT_TRUE(cell.ok());
  EXPECT_EQ((*cell)->PlaceObstacle({0, 0}).code(), absl::StatusCode::kFailedPrecondition);
}

}  // namespace
}  // namespace pmon::sim
