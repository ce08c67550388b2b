#pragma once
// The replay back end: a recorded log played back as the sensor stream, one recorded sample per
// sensor period — the log's own period, not the simulation's 2 ms: a dataset's sample_rate_hz,
// or the median interval of a CSV's stamps (sample_period_ns(); the driver stamps and paces
// with it, so a 200 Hz log streams at 200 Hz). Sources:
//   - a pmon dataset (.pmds, framework/include/pmon/framework/dataset.h): its whole-trial records
//     when it has them (pmon log import; the contact state is the labelled state from each label
//     on), else every example's samples in file order, the ground-truth contact state being the
//     example's from_state before its onset and its to_state from the onset on (−1 when the
//     dataset's states are not the task's);
//   - a CSV F/T log (pmon::ReadCsv): the contact state is unknown (−1).
// Motion commands are accepted and acknowledged by the driver but do not change the recorded
// signal (motion_changes_signal() is false); homing completes at the next sample. The recorded
// pose/twist columns are reported as the measured pose when present, NaN otherwise. Stamps are
// the driver's clock at the log's period, not the recorded ones: the recorded values are
// reproduced exactly, a recorded gap is not (the samples after it follow one period later).
//
// Workspace (for validating point moves): the bounding box of the task's fixture widened by
// kWorkspaceMarginX each side and kWorkspaceHeight above — the replay cannot know an arm's reach.

#include <filesystem>
#include <memory>
#include <vector>

#include "absl/status/statusor.h"
#include "pmon/scorbot/backend.h"

namespace pmon::scorbot {

class ReplayBackend final : public Backend {
 public:
  static constexpr double kWorkspaceMarginX = 0.25;  // m
  static constexpr double kWorkspaceHeight = 0.40;   // m above the fixture's top

  // Reads `path` by extension: ".pmds" as a dataset, anything else as CSV. NOT_FOUND for a
  // missing file, INVALID_ARGUMENT / DATA_LOSS from the readers, INVALID_ARGUMENT for an empty log.
  static absl::StatusOr<std::unique_ptr<ReplayBackend>> Open(const std::filesystem::path& path,
                                                             TaskModel task);
  // `contact_state` is empty (unknown) or one entry per sample. `period_ns` 0: the median
  // interval of the samples' stamps (kSamplePeriodNs for fewer than two samples).
  static absl::StatusOr<std::unique_ptr<ReplayBackend>> FromSamples(TaskModel task,
                                                                    std::vector<Sample> samples,
                                                                    std::vector<int> contact_state,
                                                                    std::int64_t period_ns = 0);

  std::string_view name() const override { return "replay"; }
  bool motion_changes_signal() const override { return false; }
  const TaskModel& task() const override { return task_; }
  std::int64_t sample_period_ns() const override { return period_ns_; }
  absl::Status Reset(const Episode& episode) override;
  absl::Status CheckWorkspace(const Pose& p) const override;
  void BeginHoming() override {}
  bool HomingComplete() const override { return true; }
  void SetTwist(const Twist& twist) override {}
  bool Step(Sample* out, int* contact_state) override;
  Pose pose() const override;
  std::vector<std::string> contacts() const override;

  const std::vector<Sample>& samples() const { return samples_; }
  const std::vector<int>& contact_states() const { return contact_state_; }
  std::size_t position() const { return next_; }

 private:
  ReplayBackend(TaskModel task, std::vector<Sample> samples, std::vector<int> contact_state,
                std::int64_t period_ns);

  TaskModel task_;
  std::vector<Sample> samples_;
  std::vector<int> contact_state_;  // one per sample
  std::size_t next_ = 0;            // the next sample Step plays
  std::int64_t period_ns_;
  double min_x_, max_x_, min_y_, max_y_;
};

}  // namespace pmon::scorbot
