#pragma once
// Outlines of a task's bodies and which contacts they make: the workpiece and fixture outlines,
// and the mapping of contact points (from MuJoCo's contact list, or from a pose alone) to the
// task's (vertex, surface) pairs, written "vertex/surface" as TaskModel::StateWithContacts
// expects. Used by the simulator's labeller (sim/cell.h), by transfers (transfer.h) and by tests.
//
// Frames and units (planar.h): task frame, m, rad. The workpiece outline is in its body frame and
// placed by a Pose of that frame; the fixture outline is in the task frame.
//
// A contact point c is assigned to the pair with the smallest score among
//   (workpiece vertex v, fixture surface s) with |v − c| < kVertexRadiusM and dist(v, s) <
//   kOnSurfaceM (fixture vertex u, workpiece surface q) with |u − c| < kVertexRadiusM and dist(u,
//   q) < kOnSurfaceM
// score = |vertex − c| + dist(vertex, surface). Only vertices that end a surface are contact
// vertices (collinear helper vertices that split a side into convex pieces are not). A point with
// no candidate is "unmapped" (counted; it does not enter the set).
//
// Thread-safe after construction (const methods only). Map(), FromPose(), WorkpieceWorld() and
// PressDirection() allocate.
//
//   PMON_ASSIGN_OR_RETURN(geometry::ContactMapper m, geometry::ContactMapper::FromTask(task));
//   const int state = task.StateWithContacts(m.FromPose({-0.06, 0.0, 0.0}));  // g3 of the L task

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "pmon/framework/task_model.h"
#include "pmon/geometry/planar.h"

namespace pmon::geometry {

inline constexpr double kVertexRadiusM = 1.5e-3;  // MuJoCo places box–box contacts at the corners
                                                  // of the overlap; 1.5 mm covers the penetration
                                                  // and the soft-contact offset under load
inline constexpr double kOnSurfaceM = 0.5e-3;     // a vertex within 0.5 mm of a side lies on it

class ContactMapper {
 public:
  static absl::StatusOr<ContactMapper> FromTask(const TaskModel& task);
  ContactMapper() = default;

  // Maps contact points (task frame, m; z dropped), the workpiece at `pose`. Sorted, unique
  // "vertex/surface" keys.
  std::vector<std::string> Map(const std::vector<Vec2>& points, const Pose& pose,
                               int* unmapped = nullptr) const;
  // Contacts from geometry alone: every contact vertex within `tol` of a side of the other body
  // (and not inside it deeper than `tol`). For constructed poses in tests and for checking start
  // poses.
  std::vector<std::string> FromPose(const Pose& pose, double tol = kOnSurfaceM) const;

  struct Side {
    std::string name;
    int from = 0, to = 0;  // vertex indices into the body's vertex list
  };
  struct Outline {
    std::vector<std::string> names;
    std::vector<Vec2> pts;  // body frame (fixture: task frame)
    std::vector<bool> contact_vertex;
    std::vector<Side> sides;
  };
  const Outline& workpiece() const { return wp_; }
  const Outline& fixture() const { return fx_; }
  // Workpiece vertices in the task frame at `pose`.
  std::vector<Vec2> WorkpieceWorld(const Pose& pose) const;

 private:
  Outline wp_, fx_;
};

// The unit direction that presses the workpiece at `pose` into the contacts of `state` (sum of the
// normals: −n of a fixture side under a workpiece vertex, +n of a workpiece side on a fixture
// vertex), task frame; zero for a state without contacts.
Vec2 PressDirection(const ContactMapper& mapper, const TaskModel& task, int state,
                    const Pose& pose);

}  // namespace pmon::geometry
