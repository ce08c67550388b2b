#pragma once
// Hand-checked poses of the L-shaped task (tasks/l_shape_planar.textproto) and the contacts they
// make, shared by the contact map's tests (geometry/test) and the simulator's labeller tests
// (sim/test: MuJoCo's contacts at the same poses). Workpiece body frame = P1, the tip's left
// corner; the slot's left corner K1 is the origin, the top is y = 0, the slot is 27 mm wide and
// 25 mm deep.

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <string>
#include <vector>

#include "pmon/geometry/planar.h"

namespace pmon::geometry::testing {

inline std::vector<std::string> Keys(std::initializer_list<const char*> k) {
  std::vector<std::string> v(k.begin(), k.end());
  std::sort(v.begin(), v.end());
  return v;
}

struct HandPose {
  Pose pose;
  std::vector<std::string> contacts;
  const char* state;
};

inline std::vector<HandPose> HandPoses() {
  const double th = 0.2, t = 0.012;  // leaning left on K1, 12 mm of peg_left below it
  return {
      {{-0.05, 0.02, 0.0}, {}, "g1"},
      {{-0.06, 0.0, 0.0}, Keys({"P1/top_left", "P2/top_left"}), "g3"},
      // P2 on the top, tilted clockwise: P1 = P2 − 20 mm (cos, sin)(−0.2).
      {{-0.03 - 0.02 * std::cos(-0.2), -0.02 * std::sin(-0.2), -0.2}, Keys({"P2/top_left"}), "g2"},
      {{-0.005, 0.0, 0.0}, Keys({"P1/top_left", "K1/tip"}), "g4"},
      {{-0.03, 0.0, 0.3}, Keys({"P1/top_left"}), "g5"},
      {{t * std::sin(th), -t * std::cos(th), th}, Keys({"K1/peg_left"}), "g7"},
      {{0.006, -0.025, 0.05}, Keys({"P1/slot_bottom"}), "g10"},
      {{0.004, -0.025, 0.0}, Keys({"P1/slot_bottom", "P2/slot_bottom"}), "g11"},
  };
}

}  // namespace pmon::geometry::testing
