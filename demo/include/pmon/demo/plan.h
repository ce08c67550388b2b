#pragma once
// The demo's trial plan: which trials `pmon demo` runs and every seed it derives from its one
// --seed. Pure functions of their arguments (deterministic, thread-safe); nothing here talks to a
// process.
//
//   const std::vector<pmon::demo::PlannedTrial> plan = pmon::demo::MakeTrialPlan(1, 10, true);
//   // plan[0].request.seed() == 1001, plan[10].name == "disturbance: mis-positioned fixture"
//
// Seeds (S = --seed): the training set is simulated with S, the fusion's calibration set with
// CalibrationSetSeed(S) = S + 500 (another recording of the same size), nominal trial i (0-based)
// runs the cell with NominalTrialSeed(S, i) = 1000·S + i + 1 and the two disturbed trials with
// 1000·S + 900 and 1000·S + 901, so trials never share a noise stream with each other or with the
// sets for S < 1000 trials. The nominal scenarios' friction and stiffness scale are drawn from one
// std::mt19937_64 seeded with ScenarioStreamSeed(S) = 7919·S + 17 (a prime multiplier and an
// offset, so that the stream of S and the simulator's own streams of S do not coincide).

#include <cstdint>
#include <string>
#include <vector>

#include "pmon/v1/controller.pb.h"

namespace pmon::demo {

// Multiplier and offset of ScenarioStreamSeed.
inline constexpr std::uint64_t kScenarioSeedPrime = 7919;
inline constexpr std::uint64_t kScenarioSeedOffset = 17;
// Trial seeds are 1000·S + k: nominal trials k = 1 … (fewer than 900), disturbed trials 900, 901.
inline constexpr std::uint64_t kTrialSeedStride = 1000;
inline constexpr std::uint64_t kFixtureTrialSeed = 900;
inline constexpr std::uint64_t kSlipTrialSeed = 901;
// The calibration set's seed offset.
inline constexpr std::uint64_t kCalibrationSeedOffset = 500;

// Nominal scenarios: Coulomb friction μ uniform in [0.25, 0.35), contact stiffness scale uniform
// in [0.8, 1.25), the sensor noise as simulated (scale 1).
inline constexpr double kFrictionLo = 0.25, kFrictionHi = 0.35;
inline constexpr double kStiffnessLo = 0.8, kStiffnessHi = 1.25;

// The mis-positioned fixture: 22 mm further left than planned (dx, m), so the first landing
// misses the corner P2 lands on and meets a different contact.
inline constexpr double kFixtureOffsetM = 0.022;
// The slip in the gripper before the slide across K1: at step 3, −0.12 rad and +2 mm in y.
inline constexpr int kSlipStep = 3;
inline constexpr double kSlipRotationRad = -0.12;
inline constexpr double kSlipOffsetM = 0.002;

std::uint64_t ScenarioStreamSeed(std::uint64_t seed);
std::uint64_t NominalTrialSeed(std::uint64_t seed, int index);
std::uint64_t CalibrationSetSeed(std::uint64_t seed);

struct PlannedTrial {
  std::string name;            // "trial 1", …, "disturbance: …"
  v1::RunTaskRequest request;  // seed, scenario or disturbance, record_samples = true
  bool nominal = true;
};

// `nominal_trials` nominal trials (names "trial 1" …), then, with `disturbances`, the fixture and
// the slip trial. The nominal trials come first, in order.
std::vector<PlannedTrial> MakeTrialPlan(std::uint64_t seed, int nominal_trials, bool disturbances);

}  // namespace pmon::demo
