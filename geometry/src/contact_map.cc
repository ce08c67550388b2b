#include "pmon/geometry/contact_map.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>
#include <unordered_map>

namespace pmon::geometry {
namespace {

absl::Status AddBody(const pmon::v1::Body& b, ContactMapper::Outline* out) {
  const int base = static_cast<int>(out->pts.size());
  std::unordered_map<std::string, int> index;
  for (int i = 0; i < b.vertices_size(); ++i) {
    index[b.vertices(i).name()] = base + i;
    out->names.push_back(b.vertices(i).name());
    out->pts.push_back({b.vertices(i).p().x(), b.vertices(i).p().y()});
    out->contact_vertex.push_back(false);
  }
  for (const auto& s : b.surfaces()) {
    auto f = index.find(s.from()), t = index.find(s.to());
    if (f == index.end() || t == index.end()) {
      return absl::InvalidArgumentError("surface '" + s.name() + "' names an unknown vertex");
    }
    out->sides.push_back({s.name(), f->second, t->second});
    out->contact_vertex[f->second] = true;
    out->contact_vertex[t->second] = true;
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<ContactMapper> ContactMapper::FromTask(const TaskModel& task) {
  ContactMapper m;
  const auto& t = task.proto();
  if (!t.has_workpiece() || t.fixture_size() == 0) {
    return absl::InvalidArgumentError("task '" + t.name() + "' has no workpiece or no fixture");
  }
  if (auto st = AddBody(t.workpiece(), &m.wp_); !st.ok()) return st;
  for (const auto& f : t.fixture()) {
    if (auto st = AddBody(f, &m.fx_); !st.ok()) return st;
  }
  return m;
}

std::vector<Vec2> ContactMapper::WorkpieceWorld(const Pose& pose) const {
  std::vector<Vec2> w(wp_.pts.size());
  for (std::size_t i = 0; i < w.size(); ++i) w[i] = ToTask(pose, wp_.pts[i]);
  return w;
}

std::vector<std::string> ContactMapper::Map(const std::vector<Vec2>& points,
                                            const Pose& pose, int* unmapped) const {
  const std::vector<Vec2> w = WorkpieceWorld(pose);
  std::set<std::string> keys;
  int lost = 0;
  for (const Vec2& c : points) {
    double best = std::numeric_limits<double>::infinity();
    std::string key;
    for (std::size_t v = 0; v < w.size(); ++v) {
      if (!wp_.contact_vertex[v]) continue;
      const double dv = Distance(w[v], c);
      if (dv >= kVertexRadiusM) continue;
      for (const auto& s : fx_.sides) {
        const double ds = SegmentDistance(w[v], fx_.pts[s.from], fx_.pts[s.to]);
        if (ds < kOnSurfaceM && dv + ds < best) {
          best = dv + ds;
          key = wp_.names[v] + "/" + s.name;
        }
      }
    }
    for (std::size_t u = 0; u < fx_.pts.size(); ++u) {
      if (!fx_.contact_vertex[u]) continue;
      const double du = Distance(fx_.pts[u], c);
      if (du >= kVertexRadiusM) continue;
      for (const auto& q : wp_.sides) {
        const double ds = SegmentDistance(fx_.pts[u], w[q.from], w[q.to]);
        if (ds < kOnSurfaceM && du + ds < best) {
          best = du + ds;
          key = fx_.names[u] + "/" + q.name;
        }
      }
    }
    if (key.empty()) {
      ++lost;
    } else {
      keys.insert(key);
    }
  }
  if (unmapped) *unmapped = lost;
  return {keys.begin(), keys.end()};
}

std::vector<std::string> ContactMapper::FromPose(const Pose& pose, double tol) const {
  const std::vector<Vec2> w = WorkpieceWorld(pose);
  std::set<std::string> keys;
  for (std::size_t v = 0; v < w.size(); ++v) {
    if (!wp_.contact_vertex[v]) continue;
    for (const auto& s : fx_.sides) {
      if (SegmentDistance(w[v], fx_.pts[s.from], fx_.pts[s.to]) < tol) {
        keys.insert(wp_.names[v] + "/" + s.name);
      }
    }
  }
  for (std::size_t u = 0; u < fx_.pts.size(); ++u) {
    if (!fx_.contact_vertex[u]) continue;
    for (const auto& q : wp_.sides) {
      if (SegmentDistance(fx_.pts[u], w[q.from], w[q.to]) < tol) {
        keys.insert(fx_.names[u] + "/" + q.name);
      }
    }
  }
  return {keys.begin(), keys.end()};
}

Vec2 PressDirection(const ContactMapper& mapper, const TaskModel& task, int state,
                    const Pose& pose) {
  const auto& wp = mapper.workpiece();
  const auto& fx = mapper.fixture();
  const std::vector<Vec2> w = mapper.WorkpieceWorld(pose);
  Vec2 sum;
  for (const auto& c : task.state(state).contacts()) {
    for (const auto& s : fx.sides) {
      if (s.name == c.surface()) {
        const Vec2 n = OutwardNormal(fx.pts[s.from], fx.pts[s.to]);
        sum.x -= n.x;
        sum.y -= n.y;
      }
    }
    for (const auto& s : wp.sides) {
      if (s.name == c.surface()) {
        const Vec2 n = OutwardNormal(w[s.from], w[s.to]);
        sum.x += n.x;
        sum.y += n.y;
      }
    }
  }
  const double l = Norm(sum);
  if (l < 1e-9) return {};
  return {sum.x / l, sum.y / l};
}

}  // namespace pmon::geometry
