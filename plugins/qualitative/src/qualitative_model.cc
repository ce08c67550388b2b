#include "qualitative_model.h"

#include <cmath>

#include "pmon/geometry/contact_geometry.h"
#include "pmon/framework/status.h"

namespace pmon::qualitative {
namespace {

using geometry::Cross;
using geometry::Dot;
using geometry::Vec2;

constexpr int kMaxContacts = 3;
constexpr double kSplitRegularisation = 1e-9;  // parallel normals (two points on one surface):
                                               // the split is indeterminate, take the least-norm
constexpr double kSlidingMps = 1e-5;  // a contact slides (and friction acts) above 10 µm/s

}  // namespace

const char* ModeName(Mode m) {
  switch (m) {
    case Mode::kPredict:
      return "predict";
    case Mode::kLearn:
      return "learn";
    case Mode::kAuto:
      return "auto";
  }
  return "?";
}

absl::StatusOr<std::array<double, kQualAxes>> QuasiStaticWrench(const TaskModel& task,
                                                                const QualitativeConfig& config,
                                                                int state, const double pose_in[3],
                                                                const double twist[3]) {
  const auto& wp = task.proto().workpiece();
  const Vec2 grasp_b = {wp.grasp().x(), wp.grasp().y()};
  PMON_ASSIGN_OR_RETURN(
      geometry::TaskGeometry geo,
      geometry::TaskGeometry::FromTask(
          task, {grasp_b.x + config.sensor_offset_m[0], grasp_b.y + config.sensor_offset_m[1]}));
  const auto contacts = geo.contacts(state);
  const int n = static_cast<int>(contacts.size());
  if (n > kMaxContacts) return InvalidField("state.contacts", n, "<= 3");
  const geometry::Pose pose = {pose_in[0], pose_in[1], pose_in[2]};
  const Vec2 g = geometry::ToTask(pose, grasp_b);
  const Vec2 s = geometry::ToTask(pose, geo.sensor());
  const double mu = config.friction >= 0 ? config.friction : geo.friction();
  const double A = config.accommodation;
  geometry::PlacedContact pc[kMaxContacts];
  double vn0[kMaxContacts];  // commanded normal velocity at each contact
  for (int i = 0; i < n; ++i) {
    pc[i] = geometry::Place(contacts[i], pose);
    const Vec2 r = {pc[i].point.x - g.x, pc[i].point.y - g.y};
    const geometry::Twist v = geometry::ShiftTwist({twist[0], twist[1], twist[2]}, r);
    vn0[i] = Dot({v.vx, v.vy}, pc[i].normal);
  }
  // Active sets, largest first: A M λ = −vn0 on the set, λ ≥ 0, and the others separate.
  double lambda[kMaxContacts] = {0, 0, 0};
  bool found = n == 0;
  for (int size = n; size >= 1 && !found; --size) {
    for (int mask = 1; mask < (1 << n) && !found; ++mask) {
      if (__builtin_popcount(mask) != size) continue;
      int idx[kMaxContacts], m = 0;
      for (int i = 0; i < n; ++i)
        if (mask & (1 << i)) idx[m++] = i;
      // M_ij = n_i · n_j (+ regularisation), b_i = −vn0_i / A; Gaussian elimination (m ≤ 3).
      double M[kMaxContacts][kMaxContacts + 1];
      for (int a = 0; a < m; ++a) {
        for (int b = 0; b < m; ++b)
          M[a][b] = Dot(pc[idx[a]].normal, pc[idx[b]].normal) + (a == b ? kSplitRegularisation : 0);
        M[a][m] = -vn0[idx[a]] / A;
      }
      for (int c = 0; c < m; ++c) {
        int piv = c;
        for (int r = c + 1; r < m; ++r)
          if (std::abs(M[r][c]) > std::abs(M[piv][c])) piv = r;
        for (int k = 0; k <= m; ++k) std::swap(M[c][k], M[piv][k]);
        for (int r = 0; r < m; ++r) {
          if (r == c) continue;
          const double f = M[r][c] / M[c][c];
          for (int k = c; k <= m; ++k) M[r][k] -= f * M[c][k];
        }
      }
      double l[kMaxContacts] = {0, 0, 0};
      bool ok = true;
      for (int a = 0; a < m; ++a) {
        l[idx[a]] = M[a][m] / M[a][a];
        if (!(l[idx[a]] >= 0)) ok = false;
      }
      if (!ok) continue;
      // Inactive contacts must not penetrate under the resulting velocity.
      Vec2 F = {0, 0};
      for (int i = 0; i < n; ++i) F = {F.x + l[i] * pc[i].normal.x, F.y + l[i] * pc[i].normal.y};
      for (int i = 0; i < n && ok; ++i) {
        if (mask & (1 << i)) continue;
        if (vn0[i] + A * Dot(F, pc[i].normal) < 0) ok = false;
      }
      if (!ok) continue;
      for (int i = 0; i < n; ++i) lambda[i] = l[i];
      found = true;
    }
  }
  if (!found) {  // every contact separates
    for (int i = 0; i < n; ++i) lambda[i] = 0;
  }
  // The resulting motion (linear velocity of the grasp point: commanded + accommodation).
  Vec2 F = {0, 0};
  for (int i = 0; i < n; ++i)
    F = {F.x + lambda[i] * pc[i].normal.x, F.y + lambda[i] * pc[i].normal.y};
  const Vec2 vg = {twist[0] + A * F.x, twist[1] + A * F.y};
  std::array<double, kQualAxes> w = {0, 0, 0};
  for (int i = 0; i < n; ++i) {
    if (lambda[i] <= 0) continue;
    const Vec2 r = {pc[i].point.x - g.x, pc[i].point.y - g.y};
    const geometry::Twist v = geometry::ShiftTwist({vg.x, vg.y, twist[2]}, r);
    const double vt = Dot({v.vx, v.vy}, pc[i].tangent);
    const double ft = std::abs(vt) > kSlidingMps ? -mu * lambda[i] * (vt > 0 ? 1 : -1) : 0.0;
    const Vec2 f = {lambda[i] * pc[i].normal.x + ft * pc[i].tangent.x,
                    lambda[i] * pc[i].normal.y + ft * pc[i].tangent.y};
    w[0] += f.x;
    w[1] += f.y;
    w[2] += Cross({pc[i].point.x - s.x, pc[i].point.y - s.y}, f);
  }
  return w;
}

absl::StatusOr<std::vector<Template>> PredictTemplates(const TaskModel& task,
                                                       const QualitativeConfig& config) {
  std::vector<Template> out(task.num_events());
  for (int e = 0; e < task.num_events(); ++e) {
    const auto& ev = task.event(e);
    if (!ev.has_primitive() || !ev.primitive().has_start_pose()) continue;
    const auto& p = ev.primitive();
    const double pose[3] = {p.start_pose().x(), p.start_pose().y(), p.start_pose().theta()};
    const double twist[3] = {p.vx(), p.vy(), p.wz()};
    PMON_ASSIGN_OR_RETURN(auto before,
                          QuasiStaticWrench(task, config, task.event_from(e), pose, twist));
    PMON_ASSIGN_OR_RETURN(auto after,
                          QuasiStaticWrench(task, config, task.event_to(e), pose, twist));
    Template& t = out[e];
    t.predicted = true;
    for (int a = 0; a < kQualAxes; ++a) {
      const double d = after[a] - before[a];
      const double band = a == 2 ? config.deadband_nm : config.deadband_n;
      t.change[a] = d;
      t.symbol[a] = d > band ? 1 : (d < -band ? -1 : 0);
    }
  }
  return out;
}

RecognizeCode Observe(const EventWindow& window, const QualitativeConfig& config,
                      Observation* out) {
  if (!(window.sample_rate_hz > 0)) return RecognizeCode::kBadInput;
  const double rate = window.sample_rate_hz;
  const int pre = std::max(2, static_cast<int>(std::lround(config.pre_s * rate)));
  const int delay = static_cast<int>(std::lround(config.delay_s * rate));
  const int post = std::max(1, static_cast<int>(std::lround(config.post_s * rate)));
  const int onset = window.onset_index;
  if (onset < pre || onset + delay + post > static_cast<int>(window.samples.size()))
    return RecognizeCode::kBadInput;
  for (int a = 0; a < kQualAxes; ++a) {
    const int axis = kAxes[a];
    double sum = 0, sum2 = 0, after = 0;
    // Mean and σ before (two-pass free: values are O(100 N), pre ≤ a few thousand samples, the
    // shifted sums keep the cancellation harmless).
    const double ref = window.samples[onset - pre].wrench[axis];
    for (int i = onset - pre; i < onset; ++i) {
      const double v = window.samples[i].wrench[axis];
      if (!std::isfinite(v)) return RecognizeCode::kBadInput;
      sum += v - ref;
      sum2 += (v - ref) * (v - ref);
    }
    for (int i = onset + delay; i < onset + delay + post; ++i) {
      const double v = window.samples[i].wrench[axis];
      if (!std::isfinite(v)) return RecognizeCode::kBadInput;
      after += v;
    }
    const double mean_before = ref + sum / pre;
    const double var = std::max(0.0, (sum2 - sum * sum / pre) / (pre - 1));
    const double floor = a == 2 ? config.sigma_floor_nm : config.sigma_floor_n;
    const double sigma = std::max(std::sqrt(var), floor);
    const double d = after / post - mean_before;
    out->change[a] = d;
    out->sigma[a] = sigma;
    const double band = config.k_sigma * sigma;
    out->symbol[a] = d > band ? 1 : (d < -band ? -1 : 0);
  }
  return RecognizeCode::kOk;
}

LogProbTable SymbolLogProbabilities(const QualitativeConfig& config, const Template& predicted,
                                    const std::array<std::array<int, 3>, kQualAxes>& counts) {
  LogProbTable t;
  for (int a = 0; a < kQualAxes; ++a) {
    double p[3];
    if (config.mode == Mode::kPredict) {
      for (int s = 0; s < 3; ++s) {
        p[s] = !predicted.predicted             ? 1.0 / 3
               : (s == predicted.symbol[a] + 1) ? config.predict_confidence
                                                : (1 - config.predict_confidence) / 2;
      }
    } else {
      double total = 0;
      for (int s = 0; s < 3; ++s) {
        p[s] = counts[a][s] + config.laplace;
        if (config.mode == Mode::kAuto && predicted.predicted && s == predicted.symbol[a] + 1)
          p[s] += config.prior_weight;
        total += p[s];
      }
      for (double& q : p) q /= total;
    }
    for (int s = 0; s < 3; ++s) t[a][s] = std::log(p[s]);
  }
  return t;
}

}  // namespace pmon::qualitative
