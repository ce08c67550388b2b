#include "pmon/geometry/contact_geometry.h"

#include <cmath>
#include <map>

#include "pmon/framework/status.h"

namespace pmon::geometry {
namespace {

constexpr double kMinSurfaceM = 1e-6;  // a side shorter than 1 µm has no normal

struct BodyIndex {
  std::map<std::string, Vec2> vertices;
  std::map<std::string, std::pair<Vec2, Vec2>> surfaces;
};

BodyIndex Index(const pmon::v1::Body& body) {
  BodyIndex b;
  for (const auto& v : body.vertices()) b.vertices[v.name()] = {v.p().x(), v.p().y()};
  for (const auto& s : body.surfaces()) {
    auto f = b.vertices.find(s.from()), t = b.vertices.find(s.to());
    if (f != b.vertices.end() && t != b.vertices.end())
      b.surfaces[s.name()] = {f->second, t->second};
  }
  return b;
}

}  // namespace

PlacedContact Place(const ContactGeom& c, const Pose& pose) {
  PlacedContact p;
  Vec2 a, b, out, v;
  if (c.workpiece_vertex) {
    v = ToTask(pose, c.vertex);
    a = c.a;
    b = c.b;
    out = c.outward;
    p.normal = out;
  } else {
    v = c.vertex;
    a = ToTask(pose, c.a);
    b = ToTask(pose, c.b);
    out = Rotate(c.outward, pose.theta);
    p.normal = {-out.x, -out.y};
  }
  p.point = v;
  p.tangent = {-p.normal.y, p.normal.x};
  p.gap = Dot({v.x - a.x, v.y - a.y}, out);
  const Vec2 ab = {b.x - a.x, b.y - a.y};
  const double len = std::hypot(ab.x, ab.y);
  const double along = Dot({v.x - a.x, v.y - a.y}, ab) / len;
  p.overhang = along < 0 ? -along : (along > len ? along - len : 0.0);
  return p;
}

absl::StatusOr<TaskGeometry> TaskGeometry::FromTask(const TaskModel& task, Vec2 sensor_body) {
  const auto& t = task.proto();
  const BodyIndex wp = Index(t.workpiece());
  BodyIndex fx;
  for (const auto& f : t.fixture()) {
    BodyIndex one = Index(f);
    fx.vertices.insert(one.vertices.begin(), one.vertices.end());
    fx.surfaces.insert(one.surfaces.begin(), one.surfaces.end());
  }
  TaskGeometry g;
  g.grasp_ = {t.workpiece().grasp().x(), t.workpiece().grasp().y()};
  g.sensor_ = sensor_body;
  g.friction_ = t.friction();
  g.states_.resize(task.num_states());
  for (int s = 0; s < task.num_states(); ++s) {
    for (const auto& c : task.state(s).contacts()) {
      ContactGeom cg;
      cg.key = c.edge() + "/" + c.surface();
      std::pair<Vec2, Vec2> surf;
      if (auto v = wp.vertices.find(c.edge()); v != wp.vertices.end()) {
        auto f = fx.surfaces.find(c.surface());
        if (f == fx.surfaces.end()) {
          return InvalidField("states[" + task.state(s).name() + "].contacts", cg.key,
                              "a workpiece vertex on a fixture surface");
        }
        cg.workpiece_vertex = true;
        cg.vertex = v->second;
        surf = f->second;
      } else if (auto u = fx.vertices.find(c.edge()); u != fx.vertices.end()) {
        auto q = wp.surfaces.find(c.surface());
        if (q == wp.surfaces.end()) {
          return InvalidField("states[" + task.state(s).name() + "].contacts", cg.key,
                              "a fixture vertex on a workpiece surface");
        }
        cg.workpiece_vertex = false;
        cg.vertex = u->second;
        surf = q->second;
      } else {
        return InvalidField("states[" + task.state(s).name() + "].contacts", cg.key,
                            "a vertex of the workpiece or the fixture");
      }
      cg.a = surf.first;
      cg.b = surf.second;
      const double len = Distance(cg.a, cg.b);
      if (!(len > kMinSurfaceM)) {
        return InvalidField("surfaces[" + c.surface() + "].length_m", len, "> 1e-6");
      }
      cg.outward = OutwardNormal(cg.a, cg.b);
      g.states_[s].push_back(cg);
    }
    g.max_contacts_ = std::max<int>(g.max_contacts_, g.states_[s].size());
  }
  return g;
}

}  // namespace pmon::geometry
