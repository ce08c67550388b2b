#include "pmon/demo/plan.h"

#include <gtest/gtest.h>

#include <set>

namespace pmon::demo {
namespace {

TEST(DemoPlan, DerivedSeedsAreTheDocumentedFunctions) {
  EXPECT_EQ(ScenarioStreamSeed(1), 7936u);   // 7919·1 + 17
  EXPECT_EQ(ScenarioStreamSeed(3), 23774u);  // 7919·3 + 17
  EXPECT_EQ(NominalTrialSeed(1, 0), 1001u);
  EXPECT_EQ(NominalTrialSeed(4, 9), 4010u);
  EXPECT_EQ(CalibrationSetSeed(2), 502u);
}

TEST(DemoPlan, NominalTrialsThenTheTwoDisturbances) {
  const auto plan = MakeTrialPlan(2, 3, true);
  ASSERT_EQ(plan.size(), 5u);
  for (int i = 0; i < 3; ++i) {
    const auto& t = plan[i];
    EXPECT_EQ(t.name, "trial " + std::to_string(i + 1));
    EXPECT_TRUE(t.nominal);
    EXPECT_EQ(t.request.seed(), 2001u + i);
    EXPECT_EQ(t.request.scenario().seed(), t.request.seed());
    EXPECT_GE(t.request.scenario().friction(), kFrictionLo);
    EXPECT_LT(t.request.scenario().friction(), kFrictionHi);
    EXPECT_GE(t.request.scenario().stiffness_scale(), kStiffnessLo);
    EXPECT_LT(t.request.scenario().stiffness_scale(), kStiffnessHi);
    EXPECT_EQ(t.request.scenario().noise_scale(), 1.0);
    EXPECT_TRUE(t.request.record_samples());
    EXPECT_EQ(t.request.disturbances_size(), 0);
  }
  EXPECT_EQ(plan[3].name, "disturbance: mis-positioned fixture");
  EXPECT_FALSE(plan[3].nominal);
  EXPECT_EQ(plan[3].request.seed(), 2900u);
  ASSERT_EQ(plan[3].request.disturbances_size(), 1);
  EXPECT_EQ(plan[3].request.disturbances(0).kind(), "fixture");
  EXPECT_EQ(plan[3].request.disturbances(0).dx(), kFixtureOffsetM);
  EXPECT_EQ(plan[4].name, "disturbance: slip in the gripper");
  EXPECT_EQ(plan[4].request.seed(), 2901u);
  ASSERT_EQ(plan[4].request.disturbances_size(), 1);
  EXPECT_EQ(plan[4].request.disturbances(0).kind(), "slip");
  EXPECT_EQ(plan[4].request.disturbances(0).at_step(), kSlipStep);
  EXPECT_EQ(plan[4].request.disturbances(0).dtheta(), kSlipRotationRad);
  EXPECT_EQ(plan[4].request.disturbances(0).dy(), kSlipOffsetM);
  EXPECT_TRUE(plan[4].request.record_samples());
}

TEST(DemoPlan, DeterministicPerSeedAndDifferentAcrossSeeds) {
  const auto a = MakeTrialPlan(1, 10, false), b = MakeTrialPlan(1, 10, false),
             c = MakeTrialPlan(2, 10, false);
  ASSERT_EQ(a.size(), 10u);
  std::set<double> frictions;
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].request.SerializeAsString(), b[i].request.SerializeAsString());
    EXPECT_NE(a[i].request.scenario().friction(), c[i].request.scenario().friction());
    frictions.insert(a[i].request.scenario().friction());
  }
  EXPECT_EQ(frictions.size(), 10u);  // ten draws of one stream, not one draw ten times
  // The first trials do not depend on how many follow.
  EXPECT_EQ(MakeTrialPlan(1, 3, true)[2].request.SerializeAsString(),
            a[2].request.SerializeAsString());
}

}  // namespace
}  // namespace pmon::demo
