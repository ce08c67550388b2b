#include "pmon/sim/physical_fault.h"

#include <string>

#include "pmon/framework/status.h"

namespace pmon::sim {

std::string_view PhysicalFaultName(PhysicalFault fault) {
  switch (fault) {
    case PhysicalFault::kNone: return "";
    case PhysicalFault::kJam: return "jam";
    case PhysicalFault::kMisgrasp: return "misgrasp";
    case PhysicalFault::kSlip: return "slip";
    case PhysicalFault::kCollision: return "collision";
  }
  return "";
}

absl::StatusOr<PhysicalFault> ParsePhysicalFault(std::string_view name) {
  if (name.empty() || name == "none") return PhysicalFault::kNone;
  for (auto f : {PhysicalFault::kJam, PhysicalFault::kMisgrasp, PhysicalFault::kSlip,
                 PhysicalFault::kCollision}) {
    if (name == PhysicalFaultName(f)) return f;
  }
  return InvalidField("fault", "'" + std::string(name) + "'",
                      "one of jam, misgrasp, slip, collision (or none)");
}

}  // namespace pmon::sim
