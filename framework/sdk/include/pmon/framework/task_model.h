#pragma once
// The task model: an assembly task loaded from a protobuf text-format file (proto/pmon/v1/
// task.proto), validated once, and indexed for the monitors and the controller.
//
// States and events keep their file order; their index is their position (event k is e_{k+1} of
// the paper's Table 2 for tasks/l_shape_planar.textproto). The admissible events of a state are
// the events leaving it, in file order. Immutable after loading, so safe to share across threads.

#include <filesystem>
#include <span>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "absl/status/statusor.h"
#include "pmon/v1/task.pb.h"

namespace pmon {

class TaskModel {
 public:
  // Parses and validates. Errors name the problem: a parse error with its line, an unknown
  // state, a duplicate event, an unreachable goal, a contact naming a missing edge or surface.
  static absl::StatusOr<TaskModel> FromTextFile(const std::filesystem::path& path);
  static absl::StatusOr<TaskModel> FromText(std::string_view text);
  static absl::StatusOr<TaskModel> FromProto(pmon::v1::Task task);

  const pmon::v1::Task& proto() const { return task_; }
  const std::string& name() const { return task_.name(); }

  int num_states() const { return task_.states_size(); }
  int num_events() const { return task_.events_size(); }
  const pmon::v1::ContactState& state(int i) const { return task_.states(i); }
  const pmon::v1::Event& event(int k) const { return task_.events(k); }
  int event_from(int k) const { return event_from_[k]; }
  int event_to(int k) const { return event_to_[k]; }

  // -1 when the name is unknown.
  int StateIndex(std::string_view name) const;
  int EventIndex(std::string_view name) const;
  // The event from → to, or -1.
  int EventBetween(int from, int to) const;

  std::span<const int> Admissible(int state) const { return admissible_[state]; }
  int initial_state() const { return initial_; }
  int goal_state() const { return goal_; }
  std::span<const int> trajectory() const { return trajectory_; }

  // The fewest events from `from` to `to` (breadth-first, ties broken by file order); empty when
  // from == to; NOT_FOUND when `to` cannot be reached.
  absl::StatusOr<std::vector<int>> ShortestPath(int from, int to) const;

  // The state whose contact set equals `contacts` (order-free), or -1. Contacts are written
  // "edge/surface".
  int StateWithContacts(std::span<const std::string> contacts) const;
  // "edge/surface" strings of a state's contacts, sorted.
  std::vector<std::string> ContactKeys(int state) const;

 private:
  TaskModel() = default;
  absl::Status Index();

  pmon::v1::Task task_;
  std::unordered_map<std::string, int> state_index_, event_index_;
  std::vector<int> event_from_, event_to_;
  std::vector<std::vector<int>> admissible_;
  std::vector<int> trajectory_;
  int initial_ = -1, goal_ = -1;
};

}  // namespace pmon
