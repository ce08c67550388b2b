#include "pmon/demo/plan.h"

#include <random>

#include "absl/strings/str_cat.h"

namespace pmon::demo {
namespace {

// A disturbed trial: the driver's default scenario with `disturbance`.
PlannedTrial Disturbed(std::string name, std::uint64_t trial_seed, v1::Disturbance disturbance) {
  PlannedTrial t;
  t.name = std::move(name);
  t.nominal = false;
  t.request.set_seed(trial_seed);
  *t.request.add_disturbances() = std::move(disturbance);
  t.request.set_record_samples(true);
  return t;
}

}  // namespace

std::uint64_t ScenarioStreamSeed(std::uint64_t seed) {
  return seed * kScenarioSeedPrime + kScenarioSeedOffset;
}

std::uint64_t NominalTrialSeed(std::uint64_t seed, int index) {
  return seed * kTrialSeedStride + static_cast<std::uint64_t>(index) + 1;
}

std::uint64_t CalibrationSetSeed(std::uint64_t seed) { return seed + kCalibrationSeedOffset; }

std::vector<PlannedTrial> MakeTrialPlan(std::uint64_t seed, int nominal_trials, bool disturbances) {
  std::vector<PlannedTrial> plan;
  // std::uniform_real_distribution is the standard library's; the published figures were
  // measured with libstdc++'s (Debian 12).
  std::mt19937_64 rng(ScenarioStreamSeed(seed));
  std::uniform_real_distribution<double> friction(kFrictionLo, kFrictionHi),
      stiffness(kStiffnessLo, kStiffnessHi);
  for (int i = 0; i < nominal_trials; ++i) {
    PlannedTrial t;
    t.name = absl::StrCat("trial ", i + 1);
    t.request.set_seed(NominalTrialSeed(seed, i));
    auto* sc = t.request.mutable_scenario();
    sc->set_friction(friction(rng));
    sc->set_stiffness_scale(stiffness(rng));
    sc->set_noise_scale(1.0);
    sc->set_seed(t.request.seed());
    t.request.set_record_samples(true);
    plan.push_back(std::move(t));
  }
  if (disturbances) {
    v1::Disturbance fixture;
    fixture.set_kind("fixture");
    fixture.set_dx(kFixtureOffsetM);
    plan.push_back(Disturbed("disturbance: mis-positioned fixture",
                             seed * kTrialSeedStride + kFixtureTrialSeed, fixture));
    v1::Disturbance slip;
    slip.set_kind("slip");
    slip.set_at_step(kSlipStep);
    slip.set_dtheta(kSlipRotationRad);
    slip.set_dy(kSlipOffsetM);
    plan.push_back(Disturbed("disturbance: slip in the gripper",
                             seed * kTrialSeedStride + kSlipTrialSeed, slip));
  }
  return plan;
}

}  // namespace pmon::demo
