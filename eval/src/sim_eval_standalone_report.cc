// pmon eval's writers of the standalone trials: the `standalone` JSON object and its table lines
// (sim_eval_standalone.h; the trials themselves are sim_eval_standalone.cc's).
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "sim_eval_standalone.h"

namespace pmon::eval::internal {

nlohmann::ordered_json StandaloneJson(const StandaloneEval& s) {
  nlohmann::ordered_json j;
  j["ran"] = s.ran;
  if (!s.note.empty()) j["note"] = s.note;
  if (!s.ran) return j;
  j["accuracy"] = s.accuracy();
  j["state_accuracy"] = s.state_accuracy();
  j["seed"] = s.seed;
  j["trials"] = s.trials;
  j["trials_reached"] = s.trials_reached;
  j["events"] = s.events;
  j["right"] = s.right;
  j["no_verdict"] = s.no_verdict;
  j["false_triggers"] = s.false_triggers;
  j["false_triggers_moving_the_state"] = s.false_trigger_moved;
  j["unknown_verdicts"] = s.unknown;
  j["wrong"] = s.wrong;
  j["recovered_at_next_event"] = s.recovered;
  j["trials_detail"] = s.trial_lines;
  j["calibration_seed"] = s.calibration_seed;
  j["p_false_alarm"] = s.p_false_alarm;
  j["p_missed"] = s.p_missed;
  j["none_evidence"] = s.none_evidence;
  j["after_change_none_evidence"] = s.after_change_none_evidence;
  j["calibration_accuracy"] = s.calibration_accuracy;
  j["no_change_model"] = s.no_change;
  j["no_change_model_used"] = s.no_change_used;
  j["calibration_triggers"] = s.calibration_triggers;
  j["calibration_false_triggers"] = s.calibration_false_triggers;
  j["calibration_told_state_right"] = s.calibration_told_right;
  j["calibration_told_state_events"] = s.calibration_told_events;
  j["chain_training"] = {{"trials", s.chain_trials},
                         {"train_examples", s.chain_train_examples},
                         {"calibration_examples", s.chain_calibration_examples}};
  return j;
}

std::string StandaloneTable(const StandaloneEval& s) {
  std::ostringstream os;
  if (s.ran) {
    os << "\nstandalone (whole trials, no state updates, seed " << s.seed << "): " << s.right << "/"
       << s.events << " changes right (" << Fmt("%.1f %%", 100 * s.accuracy())
       << "), hard state right " << Fmt("%.1f %%", 100 * s.state_accuracy()) << ", "
       << s.false_triggers << " false triggers (" << s.false_trigger_moved << " moved the state), "
       << s.recovered << " of " << s.wrong << " wrong recovered at the next change\n";
    if (s.chain_trials > 0) {
      os << "  trained with " << s.chain_trials << " chained trials: " << s.chain_train_examples
         << " training and " << s.chain_calibration_examples << " calibration examples added\n";
    }
    for (const auto& l : s.trial_lines) os << "  " << l << "\n";
  }
  return os.str();
}

}  // namespace pmon::eval::internal
