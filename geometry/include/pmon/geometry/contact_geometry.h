#pragma once
// Planar contact geometry of a task file for the model-based monitors (energy, qualitative):
// each contact state's (vertex, surface) contacts resolved to points, surfaces and normals, and
// placed for a workpiece pose. Reads the geometry from the task (tasks/*.textproto); nothing is
// hard-coded here.
//
// Conventions (task.proto, planar.h): task frame x right, y up, metres, radians. The workpiece's
// vertices are in its body frame, placed by a pose (x, y, theta) of that frame in the task frame;
// fixture vertices are in the task frame. Outlines run counter-clockwise, so a surface's outward
// normal is on the right of from → to. A contact's force direction is the unit force the
// environment exerts ON THE WORKPIECE: +outward normal of a fixture surface under a workpiece
// vertex, −outward normal of a workpiece surface resting on a fixture vertex.
//
// Thread-safe after construction (const methods); Place() does not allocate.
//
//   PMON_ASSIGN_OR_RETURN(geometry::TaskGeometry g,
//                         geometry::TaskGeometry::FromTask(task, /*sensor_body=*/{0.01, 0.138}));
//   for (const geometry::ContactGeom& c : g.contacts(state)) {
//     const geometry::PlacedContact p = geometry::Place(c, pose);  // p.normal: force direction
//   }

#include <span>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "pmon/framework/task_model.h"
#include "pmon/geometry/planar.h"

namespace pmon::geometry {

// One contact of a state, as read from the task file.
struct ContactGeom {
  std::string key;               // "vertex/surface"
  bool workpiece_vertex = true;  // true: workpiece vertex on a fixture surface
  Vec2 vertex;                   // body frame (workpiece vertex) or task frame (fixture vertex)
  Vec2 a, b;     // the surface's ends: task frame (fixture) or body frame (workpiece)
  Vec2 outward;  // the surface's outward unit normal, in the same frame as a, b
};

// A contact placed for a pose.
struct PlacedContact {
  Vec2 point;           // contact point, task frame
  Vec2 normal;          // unit force direction on the workpiece, task frame
  Vec2 tangent;         // normal rotated +90°
  double gap = 0;       // signed distance of the vertex from the surface's line (> 0: apart), m
  double overhang = 0;  // how far the vertex lies beyond the surface's ends along it (>= 0), m
};

PlacedContact Place(const ContactGeom& c, const Pose& pose);

class TaskGeometry {
 public:
  // Resolves every state's contacts. INVALID_ARGUMENT when a contact names a vertex and a
  // surface that are not one workpiece and one fixture element, or a surface of zero length.
  // `sensor_body` is the F/T sensor's point in the workpiece body frame.
  static absl::StatusOr<TaskGeometry> FromTask(const TaskModel& task, Vec2 sensor_body);

  std::span<const ContactGeom> contacts(int state) const { return states_[state]; }
  int num_states() const { return static_cast<int>(states_.size()); }
  int max_contacts() const { return max_contacts_; }
  Vec2 grasp() const { return grasp_; }    // body frame
  Vec2 sensor() const { return sensor_; }  // body frame
  double friction() const { return friction_; }

 private:
  std::vector<std::vector<ContactGeom>> states_;
  int max_contacts_ = 0;
  Vec2 grasp_, sensor_;
  double friction_ = 0;
};

}  // namespace pmon::geometry
