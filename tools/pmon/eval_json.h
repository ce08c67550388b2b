#pragma once
// JSON pieces shared by `pmon eval`'s modes (eval_commands.cc, eval_data_commands.cc).
//
//   j["confusion"] = ConfusionJson(result.confusion);  // rows = true class, columns = predicted

#include <nlohmann/json.hpp>

#include "pmon/eval/metrics.h"

namespace pmon::cli {

// The confusion matrix as an array of rows (true class), each an array of counts per predicted
// class, in the matrix's class order.
nlohmann::json ConfusionJson(const eval::ConfusionMatrix& m);

}  // namespace pmon::cli
