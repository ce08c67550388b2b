#include "pmon/monitor/verdict_trail.h"

#include <algorithm>
#include <chrono>
#include <cstring>

namespace pmon::monitor {
namespace {

template <std::size_t N>
void CopyText(std::array<char, N>& to, std::string_view from) {
  const std::size_t n = std::min(from.size(), N - 1);
  std::memcpy(to.data(), from.data(), n);
  to[n] = '\0';
}

}  // namespace

VerdictTrail::VerdictTrail() : window_(kWindowSamples) {}

void VerdictTrail::Add(const PipelineVerdict& v, std::int64_t server_ns,
                       std::span<const Sample> window, std::uint64_t stream) {
  const std::int64_t wall = std::chrono::duration_cast<std::chrono::nanoseconds>(
                                std::chrono::system_clock::now().time_since_epoch())
                                .count();
  std::lock_guard<std::mutex> l(mu_);
  Entry& e = ring_[added_++ % kVerdicts];
  e.stream = stream;
  e.event_id = v.event_id;
  e.wall_ns = wall;
  e.trigger_stamp_ns = v.trigger_stamp_ns;
  e.server_ns = server_ns;
  e.from_state = v.from_state;
  e.event = v.event;
  e.new_state = v.new_state;
  e.confidence = v.confidence;
  e.monitors = static_cast<int>(std::min<std::size_t>(v.monitors.size(), kMonitors));
  for (int i = 0; i < e.monitors; ++i) {
    const MonitorAnswer& a = v.monitors[static_cast<std::size_t>(i)];
    MonitorEntry& m = e.monitor[static_cast<std::size_t>(i)];
    CopyText(m.name, a.name);
    m.code = a.code;
    m.faulted = a.faulted;
    m.confidence = a.confidence;
    m.event = a.ok() && a.best < static_cast<int>(v.admissible.size())
                  ? v.admissible[static_cast<std::size_t>(a.best)]
                  : -1;
  }
  CopyText(e.error, v.error);
  e.belief = v.belief;
  if (!window.empty()) {
    const std::size_t n = std::min<std::size_t>(window.size(), kWindowSamples);
    std::copy(window.end() - static_cast<std::ptrdiff_t>(n), window.end(), window_.begin());
    window_len_ = static_cast<int>(n);
    window_stream_ = stream;
    window_event_ = v.event_id;
    window_trigger_ = v.trigger_stamp_ns;
  }
}

VerdictTrail::Snapshot VerdictTrail::Take() const {
  Snapshot s;
  std::lock_guard<std::mutex> l(mu_);
  const std::uint64_t n = std::min<std::uint64_t>(added_, kVerdicts);
  for (std::uint64_t i = 0; i < n; ++i) s.verdicts.push_back(ring_[(added_ - 1 - i) % kVerdicts]);
  s.window.stream = window_stream_;
  s.window.event_id = window_event_;
  s.window.trigger_stamp_ns = window_trigger_;
  for (int i = 0; i < window_len_; ++i) {
    const Sample& x = window_[static_cast<std::size_t>(i)];
    s.window.stamp_ns.push_back(x.stamp_ns);
    for (int a = 0; a < kWrenchAxes; ++a) s.window.wrench[a].push_back(x.wrench[a]);
  }
  return s;
}

}  // namespace pmon::monitor
