#pragma once
// Physical faults of the simulated cell (issue 15): failures made by the contact dynamics, not
// drawn on the signals. Each is part of the MuJoCo model or of its parameters:
//
//   jam        the fixture's Coulomb friction raised to kJamFriction (a dry, fouled or burred
//              surface): sliding needs several times the force, the part sticks and slips;
//   misgrasp   the part sits rotated by kMisgraspAngle and shifted by kMisgraspOffset (along the
//              tool axis) in the fingers: the arm puts it where a good grasp would have been, so
//              it meets the fixture at other points and angles than the plan;
//   slip       the part is held by friction only: a slide joint along the tool axis and a hinge at
//              the grasp point, each with dry friction (MuJoCo frictionloss kSlipForce, kSlipTorque)
//              and a stroke of ±kSlipRangeM: a contact force beyond the grip pushes the part
//              through the fingers;
//   collision  an unmodelled box (a mocap body, not in the task file, invisible to the labeller)
//              placed kObstacleGap ahead of the part's leading vertex when the primitive starts.
//
// The magnitudes are scenario parameters: ScenarioParameters.extra[key] with the keys below, drawn
// per attempt by the generator (GeneratorOptions.fault_ranges) and so recorded in every example;
// a missing key takes the default. The kind is EventExample.fault ("jam", "misgrasp", "slip",
// "collision"; "" nominal). Slip and collision change the model's structure (CellOptions.fault
// builds them in); jam and misgrasp are applied at Cell::Reset.

#include <string_view>

#include "absl/status/statusor.h"

namespace pmon::sim {

enum class PhysicalFault { kNone, kJam, kMisgrasp, kSlip, kCollision };

// "", "jam", "misgrasp", "slip", "collision".
std::string_view PhysicalFaultName(PhysicalFault fault);
// The inverse ("" and "none" are kNone); INVALID_ARGUMENT naming the accepted kinds otherwise.
absl::StatusOr<PhysicalFault> ParsePhysicalFault(std::string_view name);

// ScenarioParameters.extra keys, and the defaults used when a key is absent.
inline constexpr char kJamFriction[] = "fault_jam_friction";  // Coulomb μ of the fixture
inline constexpr double kDefaultJamFriction = 1.1;
inline constexpr char kMisgraspAngle[] = "fault_misgrasp_angle_rad";  // part rotation, CCW
inline constexpr double kDefaultMisgraspAngle = 0.05;
inline constexpr char kMisgraspOffset[] = "fault_misgrasp_offset_m";  // along the tool axis
inline constexpr double kDefaultMisgraspOffset = 0.002;
inline constexpr char kSlipForce[] = "fault_slip_force_n";  // grip friction along the tool axis
inline constexpr double kDefaultSlipForce = 4.0;
inline constexpr char kSlipTorque[] = "fault_slip_torque_nm";  // grip friction moment
inline constexpr double kDefaultSlipTorque = 0.06;
inline constexpr char kObstacleGap[] = "fault_obstacle_gap_m";  // free travel before the impact
inline constexpr double kDefaultObstacleGap = 0.002;

inline constexpr double kSlipRangeM = 0.006;        // stroke of the part in the fingers, ±
inline constexpr double kSlipRangeRad = 0.25;       // rotation in the fingers, ±
inline constexpr double kObstacleHalfSideM = 0.004;  // the unmodelled box: 8 mm square

}  // namespace pmon::sim
