#pragma once
// Recorded test data for the monitor server's tests: the UCI "Robot Execution Failures" lp1 set
// (CC BY 4.0, L. Seabra Lopes & L. M. Camarinha-Matos), 88 windows of 15 F/T samples recorded
// over 315 ms (47.6 Hz) after a failure on an approach to grasp, and a small task whose four
// events are its outcomes. Read from $PMON_SOURCE_DIR/../shared/data (never copied into the repo).
#include <gtest/gtest.h>

#include <cstdint>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "pmon/framework/dataset.h"
#include "pmon/framework/uci.h"

namespace pmon::monitor::testing {

inline constexpr std::int64_t kUciPeriodNs = 21'000'000;  // 315 ms / 15 samples
inline constexpr double kUciRateHz = 1e9 / kUciPeriodNs;
inline constexpr int kUciWindow = 15;

// The task file the lp1 windows belong to (tasks/uci_lp1.textproto), and its text.
inline std::string UciTaskPath(const std::string& source_dir) {
  return source_dir + "/tasks/uci_lp1.textproto";
}
inline std::string UciTaskText(const std::string& source_dir) {
  std::ifstream f(UciTaskPath(source_dir));
  std::stringstream ss;
  ss << f.rdbuf();
  EXPECT_FALSE(ss.str().empty()) << UciTaskPath(source_dir);
  return ss.str();
}

// The 88 windows as a dataset (onset 0, from_state "approach", ids "lp1-0" …), stamped back to
// back at kUciPeriodNs, read with the framework's ParseUciFile. A file that does not parse is a
// test failure naming the line, and an empty dataset.
inline Dataset ReadUciLp1(const std::string& source_dir) {
  Dataset d;
  d.header.set_format(kDatasetFormat);
  d.header.set_version(1);
  d.header.set_sample_rate_hz(kUciRateHz);
  d.header.set_task("uci_lp1");
  d.header.set_source("uci:lp1");
  d.header.set_attribution("UCI Robot Execution Failures, CC BY 4.0, doi:10.24432/C5M89N");
  for (const char* e : {"normal", "collision", "fr_collision", "obstruction"}) {
    d.header.add_event_names(e);
  }
  auto uci = ParseUciFile(source_dir + "/../shared/data/uci-robot-execution-failures/lp1.data");
  if (!uci.ok()) {
    ADD_FAILURE() << uci.status();
    return d;
  }
  std::int64_t t = 0;
  for (const UciInstance& inst : *uci) {
    auto& ex = d.examples.emplace_back();
    ex.set_event(inst.label);
    ex.set_from_state("approach");
    ex.set_to_state(ex.event());
    ex.set_id("lp1-" + std::to_string(d.examples.size() - 1));
    std::vector<Sample> s(kUciSamples);
    for (int k = 0; k < kUciSamples; ++k) {
      s[k].stamp_ns = (t += kUciPeriodNs);
      for (int c = 0; c < kUciChannels; ++c) s[k].wrench[c] = inst.values[k][c];
    }
    AppendSamples(s, ex.mutable_samples());
  }
  return d;
}

}  // namespace pmon::monitor::testing
