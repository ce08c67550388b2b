#pragma once
// pmon-monitor's early-verdict options (early_rule.h; the flags: early_flags.h).

#include <vector>

#include "pmon/framework/early_verdict.h"

namespace pmon::monitor {

// pmon-monitor's flags (flags only, not in the configuration file).
struct EarlyOptions {
  bool enabled = true;  // fit at Calibrate and hand out; off: finals only, as before
  // Samples from the trigger (at 500 Hz: 128, 192, 256, 384 ms); each below the window's.
  std::vector<int> checkpoints = {64, 96, 128, 192};
  StoppingRuleOptions rule;  // target_precision 0.99, min_fired 20
};

}  // namespace pmon::monitor
