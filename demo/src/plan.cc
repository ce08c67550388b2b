#include "pmon/demo/plan.h"

#include <random>

#include "absl/strings/str_cat.h"

namespace pmon::demo {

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
    PlannedTrial f;
    f.name = "disturbance: mis-positioned fixture";
    f.nominal = false;
    f.request.set_seed(seed * kTrialSeedStride + kFixtureTrialSeed);
    auto* d = f.request.add_disturbances();
    d->set_kind("fixture");
    d->set_dx(kFixtureOffsetM);
    f.request.set_record_samples(true);
    plan.push_back(std::move(f));
    PlannedTrial s;
    s.name = "disturbance: slip in the gripper";
    s.nominal = false;
    s.request.set_seed(seed * kTrialSeedStride + kSlipTrialSeed);
    auto* d2 = s.request.add_disturbances();
    d2->set_kind("slip");
    d2->set_at_step(kSlipStep);
    d2->set_dtheta(kSlipRotationRad);
    d2->set_dy(kSlipOffsetM);
    s.request.set_record_samples(true);
    plan.push_back(std::move(s));
  }
  return plan;
}

}  // namespace pmon::demo
