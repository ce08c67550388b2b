#include "pmon/scorbot/replay_backend.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "absl/strings/str_cat.h"
#include "pmon/framework/dataset.h"
#include "pmon/framework/status.h"

namespace pmon::scorbot {

absl::StatusOr<std::unique_ptr<ReplayBackend>> ReplayBackend::Open(
    const std::filesystem::path& path, TaskModel task) {
  if (!std::filesystem::exists(path)) {
    return absl::NotFoundError(absl::StrCat("--replay = ", path.string(), ": no such file"));
  }
  std::vector<Sample> samples;
  std::vector<int> states;
  std::int64_t period_ns = 0;
  if (path.extension() == ".pmds") {
    PMON_ASSIGN_OR_RETURN(Dataset ds, ReadDataset(path));
    period_ns = std::llround(1e9 / ds.header.sample_rate_hz());
    for (const auto& rec : ds.records) {
      std::vector<Sample> s = ToSamples(rec.samples());
      std::vector<int> st(s.size(), -1);
      for (const auto& l : rec.labels()) {
        if (l.state().empty()) continue;
        std::fill(st.begin() + l.index(), st.end(), task.StateIndex(l.state()));
      }
      samples.insert(samples.end(), s.begin(), s.end());
      states.insert(states.end(), st.begin(), st.end());
    }
    for (const auto& ex : ds.examples) {
      if (!ds.records.empty()) break;  // the records hold the whole trials
      std::vector<Sample> s = ToSamples(ex.samples());
      const int from = task.StateIndex(ex.from_state());
      const int to = task.StateIndex(ex.to_state());
      for (std::size_t i = 0; i < s.size(); ++i) {
        states.push_back(static_cast<int>(i) < ex.onset_index() ? from : to);
      }
      samples.insert(samples.end(), s.begin(), s.end());
    }
  } else {
    PMON_ASSIGN_OR_RETURN(SignalRecord rec, ReadCsv(path, kSampleRateHz));
    samples = std::move(rec.samples);
  }
  if (samples.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat("--replay = ", path.string(), ": the log holds no samples"));
  }
  return FromSamples(std::move(task), std::move(samples), std::move(states), period_ns);
}

absl::StatusOr<std::unique_ptr<ReplayBackend>> ReplayBackend::FromSamples(
    TaskModel task, std::vector<Sample> samples, std::vector<int> contact_state,
    std::int64_t period_ns) {
  if (samples.empty()) return absl::InvalidArgumentError("replay: the log holds no samples");
  if (period_ns < 0) return InvalidField("replay period_ns", period_ns, ">= 0");
  if (period_ns == 0) {
    std::vector<std::int64_t> d;
    for (std::size_t i = 1; i < samples.size(); ++i) {
      d.push_back(samples[i].stamp_ns - samples[i - 1].stamp_ns);
    }
    period_ns = kSamplePeriodNs;
    if (!d.empty()) {
      std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
      if (d[d.size() / 2] > 0) period_ns = d[d.size() / 2];
    }
  }
  if (contact_state.empty()) contact_state.assign(samples.size(), -1);
  if (contact_state.size() != samples.size()) {
    return InvalidField("replay contact_state.size()", contact_state.size(),
                        absl::StrCat("== samples.size() = ", samples.size()));
  }
  return std::unique_ptr<ReplayBackend>(new ReplayBackend(
      std::move(task), std::move(samples), std::move(contact_state), period_ns));
}

ReplayBackend::ReplayBackend(TaskModel task, std::vector<Sample> samples,
                             std::vector<int> contact_state, std::int64_t period_ns)
    : task_(std::move(task)),
      samples_(std::move(samples)),
      contact_state_(std::move(contact_state)),
      period_ns_(period_ns) {
  min_x_ = min_y_ = std::numeric_limits<double>::infinity();
  max_x_ = max_y_ = -std::numeric_limits<double>::infinity();
  for (const auto& body : task_.proto().fixture()) {
    for (const auto& v : body.vertices()) {
      min_x_ = std::min(min_x_, v.p().x());
      max_x_ = std::max(max_x_, v.p().x());
      min_y_ = std::min(min_y_, v.p().y());
      max_y_ = std::max(max_y_, v.p().y());
    }
  }
  if (!std::isfinite(min_x_)) min_x_ = max_x_ = min_y_ = max_y_ = 0.0;
  min_x_ -= kWorkspaceMarginX;
  max_x_ += kWorkspaceMarginX;
  max_y_ += kWorkspaceHeight;
}

absl::Status ReplayBackend::Reset(const Episode& episode) {
  if (episode.has_scenario) {
    const auto& s = episode.scenario;
    if (s.approach_angle_rad() != 0.0)
      return InvalidField("scenario.approach_angle_rad", s.approach_angle_rad(),
                          "unset: a replay cannot change a recorded signal");
    if (s.speed_scale() != 0.0)
      return InvalidField("scenario.speed_scale", s.speed_scale(),
                          "unset: a replay cannot change a recorded signal");
    if (s.friction() != 0.0)
      return InvalidField("scenario.friction", s.friction(),
                          "unset: a replay cannot change a recorded signal");
    if (s.stiffness_scale() != 0.0)
      return InvalidField("scenario.stiffness_scale", s.stiffness_scale(),
                          "unset: a replay cannot change a recorded signal");
    if (s.noise_scale() != 0.0)
      return InvalidField("scenario.noise_scale", s.noise_scale(),
                          "unset: a replay cannot change a recorded signal");
    for (const auto& [key, value] : s.extra()) {
      return InvalidField(absl::StrCat("scenario.extra[\"", key, "\"]"), value,
                          "a key the back end knows (replay knows none)");
    }
  }
  if (episode.has_initial_pose) {
    return absl::InvalidArgumentError(
        "initial_pose: a replay cannot place the workpiece; leave it unset");
  }
  if (episode.replay_start >= samples_.size()) {
    return absl::OutOfRangeError(absl::StrCat("replay_start = ", episode.replay_start,
                                              ". Violated constraint: < log length ",
                                              samples_.size()));
  }
  next_ = episode.replay_start;
  return absl::OkStatus();
}

absl::Status ReplayBackend::CheckWorkspace(const Pose& p) const {
  if (p.x < min_x_ || p.x > max_x_) {
    return absl::OutOfRangeError(absl::StrCat("target.x = ", p.x, ". Violated constraint: in [",
                                              min_x_, ", ", max_x_, "] m (workspace)"));
  }
  if (p.y < min_y_ || p.y > max_y_) {
    return absl::OutOfRangeError(absl::StrCat("target.y = ", p.y, ". Violated constraint: in [",
                                              min_y_, ", ", max_y_, "] m (workspace)"));
  }
  return absl::OkStatus();
}

bool ReplayBackend::Step(Sample* out, int* contact_state) {
  if (next_ >= samples_.size()) return false;
  *out = samples_[next_];
  *contact_state = contact_state_[next_];
  ++next_;
  return true;
}

Pose ReplayBackend::pose() const {
  if (next_ == 0) return {kNaN, kNaN, kNaN};
  const Sample& s = samples_[next_ - 1];
  return {s.motion[kPx], s.motion[kPy], s.motion[kPtheta]};
}

std::vector<std::string> ReplayBackend::contacts() const {
  if (next_ == 0) return {};
  const int state = contact_state_[next_ - 1];
  if (state < 0) return {};
  return task_.ContactKeys(state);
}

}  // namespace pmon::scorbot
