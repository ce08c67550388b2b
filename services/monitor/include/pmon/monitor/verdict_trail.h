#pragma once
// What the monitor's live status page shows beyond the host's counters: the last verdicts (with
// each monitor's answer and confidence, and the belief's state, entropy, novelty and `unknown`)
// and the wrench of the last scored window. The host adds
// every verdict here (MonitorHost::Record); the status page (status_page.h) snapshots it.
//
// Allocation: none in Add — a fixed ring of kVerdicts slots with fixed-size monitor names
// (plugin names are at most kMaxPluginNameLength characters) and a window buffer of
// kWindowSamples samples, all allocated at construction. Monitors beyond kMonitors and window
// samples beyond kWindowSamples (the latest are kept) are left out. Snapshot allocates.
// Threading: Add and Snapshot from any thread (one mutex, held for a copy).
//
//   VerdictTrail trail;
//   trail.Add(verdict, server_ns, window_samples, stream_id);   // on the verdict path
//   VerdictTrail::Snapshot s = trail.Take();                    // on a status request

#include <array>
#include <cstdint>
#include <mutex>
#include <span>
#include <string>
#include <vector>

#include "pmon/framework/pipeline.h"
#include "pmon/monitor/server_config.h"

namespace pmon::monitor {

class VerdictTrail {
 public:
  static constexpr int kVerdicts = 16;
  static constexpr int kMonitors = 8;
  static constexpr int kWindowSamples = 1024;
  static constexpr int kErrorChars = 160;

  struct MonitorEntry {
    std::array<char, kMaxPluginNameLength + 1> name{};
    int event = -1;  // task event index, -1 without an answer
    double confidence = 0;
    RecognizeCode code = RecognizeCode::kNotTrained;
    bool faulted = false;
  };
  struct Entry {
    std::uint64_t stream = 0, event_id = 0;
    std::int64_t wall_ns = 0;  // system clock when recorded
    std::int64_t trigger_stamp_ns = 0, server_ns = 0;
    int from_state = -1, event = -1, new_state = -1;
    double confidence = 0;
    int monitors = 0;
    std::array<MonitorEntry, kMonitors> monitor{};
    std::array<char, kErrorChars + 1> error{};
    BeliefSummary belief;  // the verdict's, copied (fixed size)
  };
  struct Window {
    std::uint64_t stream = 0, event_id = 0;
    std::int64_t trigger_stamp_ns = 0;
    std::vector<std::int64_t> stamp_ns;
    std::array<std::vector<double>, kWrenchAxes> wrench;  // fx fy fz tx ty tz, N and N·m
  };
  struct Snapshot {
    std::vector<Entry> verdicts;  // newest first
    Window window;                // empty stamp_ns when no window was recorded
  };

  VerdictTrail();
  void Add(const PipelineVerdict& v, std::int64_t server_ns, std::span<const Sample> window,
           std::uint64_t stream);
  Snapshot Take() const;

 private:
  mutable std::mutex mu_;
  std::array<Entry, kVerdicts> ring_{};
  std::uint64_t added_ = 0;
  std::uint64_t window_stream_ = 0, window_event_ = 0;
  std::int64_t window_trigger_ = 0;
  int window_len_ = 0;
  std::vector<Sample> window_;  // kWindowSamples, allocated once
};

}  // namespace pmon::monitor
