#include "pmon/framework/task_model.h"

#include <google/protobuf/io/tokenizer.h>
#include <google/protobuf/text_format.h>

#include <algorithm>
#include <cmath>
#include <deque>
#include <fstream>
#include <set>
#include <sstream>

#include "pmon/framework/status.h"

namespace pmon {
namespace {

class CollectingErrors : public google::protobuf::io::ErrorCollector {
 public:
  void AddError(int line, int column, const std::string& message) override {
    if (first_.empty()) {
      first_ = "line " + std::to_string(line + 1) + ":" + std::to_string(column + 1) + ": " +
               message;
    }
  }
  const std::string& first() const { return first_; }

 private:
  std::string first_;
};

// The numbers of a task: finite everywhere, and >= 0 where a negative value has no meaning.
absl::Status CheckFinite(const std::string& field, double v) {
  return std::isfinite(v) ? absl::OkStatus() : InvalidField(field, v, "finite");
}
absl::Status CheckNonNegative(const std::string& field, double v, std::string_view rule) {
  return std::isfinite(v) && v >= 0 ? absl::OkStatus() : InvalidField(field, v, rule);
}
absl::Status CheckPose(const std::string& field, const pmon::v1::Pose2& p) {
  PMON_RETURN_IF_ERROR(CheckFinite(field + ".x", p.x()));
  PMON_RETURN_IF_ERROR(CheckFinite(field + ".y", p.y()));
  return CheckFinite(field + ".theta", p.theta());
}

absl::Status CheckPrimitive(const std::string& where, const pmon::v1::MotionPrimitive& m) {
  PMON_RETURN_IF_ERROR(CheckFinite(where + ".vx", m.vx()));
  PMON_RETURN_IF_ERROR(CheckFinite(where + ".vy", m.vy()));
  PMON_RETURN_IF_ERROR(CheckFinite(where + ".wz", m.wz()));
  PMON_RETURN_IF_ERROR(
      CheckNonNegative(where + ".timeout_s", m.timeout_s(), "finite and >= 0 (s; 0: the default)"));
  PMON_RETURN_IF_ERROR(
      CheckNonNegative(where + ".kp", m.kp(), "finite and >= 0 (0: the default gain)"));
  PMON_RETURN_IF_ERROR(
      CheckNonNegative(where + ".ki", m.ki(), "finite and >= 0 (0: the default gain)"));
  return CheckPose(where + ".start_pose", m.start_pose());
}

struct BodyNames {
  std::set<std::string> vertices, surfaces;
};

absl::Status ValidateBody(const pmon::v1::Body& b, const std::string& where,
                          std::unordered_map<std::string, std::string>& owner, BodyNames& names) {
  if (b.name().empty()) return InvalidField(where + ".name", "\"\"", "a non-empty name");
  if (b.vertices_size() < 3) {
    return InvalidField(where + ".vertices", b.vertices_size(), "at least 3 vertices");
  }
  PMON_RETURN_IF_ERROR(CheckNonNegative(where + ".mass_kg", b.mass_kg(), "finite and >= 0 (kg)"));
  PMON_RETURN_IF_ERROR(
      CheckNonNegative(where + ".thickness_m", b.thickness_m(), "finite and >= 0 (m)"));
  PMON_RETURN_IF_ERROR(CheckFinite(where + ".grasp.x", b.grasp().x()));
  PMON_RETURN_IF_ERROR(CheckFinite(where + ".grasp.y", b.grasp().y()));
  for (const auto& v : b.vertices()) {
    if (v.name().empty()) return InvalidField(where + ".vertex.name", "\"\"", "a non-empty name");
    PMON_RETURN_IF_ERROR(CheckFinite(where + ".vertex '" + v.name() + "'.p.x", v.p().x()));
    PMON_RETURN_IF_ERROR(CheckFinite(where + ".vertex '" + v.name() + "'.p.y", v.p().y()));
    if (!owner.emplace(v.name(), b.name()).second) {
      return absl::InvalidArgumentError("duplicate vertex or surface name '" + v.name() + "' in " +
                                        where);
    }
    names.vertices.insert(v.name());
  }
  // Outline orientation: counter-clockwise, so outward normals are to the right of from → to.
  double area2 = 0;
  for (int i = 0; i < b.vertices_size(); ++i) {
    const auto& p = b.vertices(i).p();
    const auto& q = b.vertices((i + 1) % b.vertices_size()).p();
    area2 += p.x() * q.y() - q.x() * p.y();
  }
  if (!(area2 > 0)) {
    return InvalidField(where + ".vertices", "signed area " + std::to_string(area2 / 2),
                        "a counter-clockwise outline (positive area)");
  }
  for (const auto& s : b.surfaces()) {
    if (s.name().empty()) return InvalidField(where + ".surface.name", "\"\"", "a non-empty name");
    if (!names.vertices.count(s.from()) || !names.vertices.count(s.to())) {
      return absl::InvalidArgumentError("surface '" + s.name() + "' of " + where +
                                        " names a vertex the body does not have ('" + s.from() +
                                        "' or '" + s.to() + "')");
    }
    if (!owner.emplace(s.name(), b.name()).second) {
      return absl::InvalidArgumentError("duplicate vertex or surface name '" + s.name() + "' in " +
                                        where);
    }
    names.surfaces.insert(s.name());
  }
  for (const auto& piece : b.convex_pieces()) {
    for (const auto& v : piece.vertices()) {
      if (!names.vertices.count(v)) {
        return absl::InvalidArgumentError("convex piece of " + where + " names unknown vertex '" +
                                          v + "'");
      }
    }
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<TaskModel> TaskModel::FromTextFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError("cannot open task file " + path.string());
  std::stringstream ss;
  ss << in.rdbuf();
  auto model = FromText(ss.str());
  if (!model.ok()) {
    return absl::Status(model.status().code(), path.string() + ": " +
                                                   std::string(model.status().message()));
  }
  return model;
}

absl::StatusOr<TaskModel> TaskModel::FromText(std::string_view text) {
  pmon::v1::Task task;
  google::protobuf::TextFormat::Parser parser;
  CollectingErrors errors;
  parser.RecordErrorsTo(&errors);
  if (!parser.ParseFromString(std::string(text), &task)) {
    return absl::InvalidArgumentError("parse error: " + errors.first());
  }
  return FromProto(std::move(task));
}

absl::StatusOr<TaskModel> TaskModel::FromProto(pmon::v1::Task task) {
  TaskModel m;
  m.task_ = std::move(task);
  PMON_RETURN_IF_ERROR(m.Index());
  return m;
}

absl::Status TaskModel::Index() {
  const auto& t = task_;
  if (t.name().empty()) return InvalidField("task.name", "\"\"", "a non-empty name");

  // Geometry: every vertex and surface name is unique across bodies, so a contact names them
  // without saying which body.
  std::unordered_map<std::string, std::string> owner;
  std::unordered_map<std::string, BodyNames> bodies;
  // A task without geometry (recorded data labelled by class only, such as the UCI set) has no
  // bodies, and then no contacts either.
  const bool geometric = t.has_workpiece() || t.fixture_size() > 0;
  if (geometric) {
    if (!t.has_workpiece()) return absl::InvalidArgumentError("task has fixture but no workpiece");
    PMON_RETURN_IF_ERROR(
        ValidateBody(t.workpiece(), "workpiece", owner, bodies[t.workpiece().name()]));
    if (t.fixture_size() == 0) return absl::InvalidArgumentError("task has no fixture body");
  }
  for (int i = 0; i < t.fixture_size(); ++i) {
    const auto& b = t.fixture(i);
    if (bodies.count(b.name())) {
      return absl::InvalidArgumentError("duplicate body name '" + b.name() + "'");
    }
    PMON_RETURN_IF_ERROR(ValidateBody(b, "fixture[" + std::to_string(i) + "] '" + b.name() + "'",
                                      owner, bodies[b.name()]));
  }
  const std::string& wp = t.workpiece().name();
  PMON_RETURN_IF_ERROR(CheckPose("task.initial_pose", t.initial_pose()));
  PMON_RETURN_IF_ERROR(
      CheckNonNegative("task.friction", t.friction(), "finite and >= 0 (Coulomb coefficient)"));

  if (t.states_size() == 0) return absl::InvalidArgumentError("task has no contact states");
  std::set<std::set<std::string>> contact_sets;
  for (int i = 0; i < t.states_size(); ++i) {
    const auto& s = t.states(i);
    if (s.name().empty()) return InvalidField("states[" + std::to_string(i) + "].name", "\"\"",
                                              "a non-empty name");
    if (!state_index_.emplace(s.name(), i).second) {
      return absl::InvalidArgumentError("duplicate state '" + s.name() + "'");
    }
    std::set<std::string> keys;
    for (const auto& c : s.contacts()) {
      auto e = owner.find(c.edge());
      if (e == owner.end() || !bodies[e->second].vertices.count(c.edge())) {
        return absl::InvalidArgumentError("state '" + s.name() + "': contact names missing edge '" +
                                          c.edge() + "'");
      }
      auto f = owner.find(c.surface());
      if (f == owner.end() || !bodies[f->second].surfaces.count(c.surface())) {
        return absl::InvalidArgumentError("state '" + s.name() +
                                          "': contact names missing surface '" + c.surface() + "'");
      }
      if ((e->second == wp) == (f->second == wp)) {
        return absl::InvalidArgumentError(
            "state '" + s.name() + "': contact " + c.edge() + "/" + c.surface() +
            " must join the workpiece and the fixture (one side each)");
      }
      if (!keys.insert(c.edge() + "/" + c.surface()).second) {
        return absl::InvalidArgumentError("state '" + s.name() + "': duplicate contact " +
                                          c.edge() + "/" + c.surface());
      }
    }
    if (geometric && !contact_sets.insert(keys).second) {
      return absl::InvalidArgumentError("state '" + s.name() +
                                        "' has the same contact set as an earlier state");
    }
  }

  admissible_.assign(t.states_size(), {});
  for (int k = 0; k < t.events_size(); ++k) {
    const auto& e = t.events(k);
    if (e.name().empty()) return InvalidField("events[" + std::to_string(k) + "].name", "\"\"",
                                              "a non-empty name");
    if (!event_index_.emplace(e.name(), k).second) {
      return absl::InvalidArgumentError("duplicate event '" + e.name() + "'");
    }
    PMON_RETURN_IF_ERROR(CheckPrimitive("event '" + e.name() + "'.primitive", e.primitive()));
    const int from = StateIndex(e.from()), to = StateIndex(e.to());
    if (from < 0) {
      return absl::InvalidArgumentError("event '" + e.name() + "': unknown state '" + e.from() + "'");
    }
    if (to < 0) {
      return absl::InvalidArgumentError("event '" + e.name() + "': unknown state '" + e.to() + "'");
    }
    if (from == to) {
      return absl::InvalidArgumentError("event '" + e.name() + "' leaves and enters the same state");
    }
    for (int j : admissible_[from]) {
      if (event_to_[j] == to) {
        return absl::InvalidArgumentError("duplicate event '" + e.name() + "': '" +
                                          t.events(j).name() + "' already goes " + e.from() +
                                          " → " + e.to());
      }
    }
    event_from_.push_back(from);
    event_to_.push_back(to);
    admissible_[from].push_back(k);
  }

  initial_ = StateIndex(t.initial_state());
  if (initial_ < 0) {
    return absl::InvalidArgumentError("initial_state: unknown state '" + t.initial_state() + "'");
  }
  goal_ = StateIndex(t.goal_state());
  if (goal_ < 0) {
    return absl::InvalidArgumentError("goal_state: unknown state '" + t.goal_state() + "'");
  }
  if (auto path = ShortestPath(initial_, goal_); !path.ok()) {
    return absl::InvalidArgumentError("goal unreachable: no events lead from '" +
                                      t.initial_state() + "' to '" + t.goal_state() + "'");
  }
  int at = initial_;
  for (const auto& name : t.trajectory()) {
    const int k = EventIndex(name);
    if (k < 0) return absl::InvalidArgumentError("trajectory: unknown event '" + name + "'");
    if (event_from_[k] != at) {
      return absl::InvalidArgumentError("trajectory: event '" + name + "' leaves '" + t.events(k).from() +
                                        "' but the trajectory is in '" + t.states(at).name() + "'");
    }
    trajectory_.push_back(k);
    at = event_to_[k];
  }
  if (!trajectory_.empty() && at != goal_) {
    return absl::InvalidArgumentError("trajectory ends in '" + t.states(at).name() +
                                      "', not the goal '" + t.goal_state() + "'");
  }
  return absl::OkStatus();
}

int TaskModel::StateIndex(std::string_view name) const {
  auto it = state_index_.find(std::string(name));
  return it == state_index_.end() ? -1 : it->second;
}

int TaskModel::EventIndex(std::string_view name) const {
  auto it = event_index_.find(std::string(name));
  return it == event_index_.end() ? -1 : it->second;
}

int TaskModel::EventBetween(int from, int to) const {
  if (from < 0 || from >= num_states()) return -1;
  for (int k : admissible_[from]) {
    if (event_to_[k] == to) return k;
  }
  return -1;
}

absl::StatusOr<std::vector<int>> TaskModel::ShortestPath(int from, int to) const {
  if (from < 0 || from >= num_states() || to < 0 || to >= num_states()) {
    return absl::InvalidArgumentError("ShortestPath: state index out of range");
  }
  std::vector<int> via(num_states(), -1);  // event that first reached each state
  std::vector<bool> seen(num_states(), false);
  std::deque<int> queue{from};
  seen[from] = true;
  while (!queue.empty()) {
    const int s = queue.front();
    queue.pop_front();
    if (s == to) break;
    for (int k : admissible_[s]) {
      const int n = event_to_[k];
      if (!seen[n]) {
        seen[n] = true;
        via[n] = k;
        queue.push_back(n);
      }
    }
  }
  if (!seen[to]) {
    return absl::NotFoundError("no path from '" + state(from).name() + "' to '" + state(to).name() +
                               "'");
  }
  std::vector<int> path;
  for (int s = to; s != from; s = event_from_[via[s]]) path.push_back(via[s]);
  std::reverse(path.begin(), path.end());
  return path;
}

std::vector<std::string> TaskModel::ContactKeys(int state) const {
  std::vector<std::string> keys;
  for (const auto& c : task_.states(state).contacts()) keys.push_back(c.edge() + "/" + c.surface());
  std::sort(keys.begin(), keys.end());
  return keys;
}

int TaskModel::StateWithContacts(std::span<const std::string> contacts) const {
  std::vector<std::string> want(contacts.begin(), contacts.end());
  std::sort(want.begin(), want.end());
  want.erase(std::unique(want.begin(), want.end()), want.end());
  for (int i = 0; i < num_states(); ++i) {
    if (ContactKeys(i) == want) return i;
  }
  return -1;
}

}  // namespace pmon
