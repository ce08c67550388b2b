// The "energy" monitor, after Dutré, Bruyninckx & De Schutter (1996): model-based, no training.
// For each admissible event the target state's contact formation is tested against the measured
// wrench, the workpiece's pose and twist after the onset: ideal contact wrenches lie in the cone
// spanned by the formation's contact normals (with Coulomb friction) and do no work on the motions
// the contacts allow, and the contacts are closed. The error is minimised over the workpiece's
// pose offset ν = (δx, δy, δθ) by coordinate-wise golden-section search; the least error wins.
// docs/energy.md gives the formula, the parameters and where quasi-statics breaks.
//
// Recognize is allocation-free and thread-safe: fixed-size scratch on the stack; the task
// geometry is read-only after Configure.
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <nlohmann/json.hpp>
#include <sstream>

#include "energy_options.pb.h"
#include "pmon/geometry/contact_geometry.h"
#include "pmon/framework/model_blob.h"
#include "pmon/framework/options.h"
#include "pmon/framework/plugin_export.h"
#include "pmon/framework/plugin_helpers.h"
#include "pmon/framework/status.h"

namespace pmon::energy {
namespace {

using Json = nlohmann::json;
using geometry::Cross;
using geometry::Dot;
using geometry::Pose;
using geometry::Vec2;

constexpr std::uint32_t kPayloadVersion = 1;
constexpr char kKind[] = "energy";
constexpr int kMaxBlocks = 128;                   // blocks per window (duration_s / block_s)
constexpr int kMaxContacts = 3;                   // contacts per formation (the planar rigid limit)
constexpr int kMaxGenerators = 2 * kMaxContacts;  // friction-cone edges
constexpr double kNegInf = -std::numeric_limits<double>::infinity();
constexpr double kSingularPivot = 1e-12;  // a normal-equation pivot below this: subset skipped
constexpr double kGolden = 0.6180339887498949;

struct EnergyConfig {
  double skip_s = 0.05;          // after the onset: impact and wrist ringing (≈60 Hz) excluded
  double duration_s = 0.2;       // analysed stretch after the skip
  double block_s = 0.016;        // block means (1–2 wrist ringing periods) before the model
  double sigma_force_n = 0.5;    // scale of the unexplained wrench (N; moments / length_scale_m)
  double length_scale_m = 0.05;  // moment ↔ force: residual moment / L counts as a force
  double sigma_velocity_mps = 0.002;  // scale of the contacts' normal velocity
  double sigma_gap_m = 0.0005;        // scale of the contact closure (gap, overhang); 0 = term off
  double nu_range_m = 0.002;          // search half-range of δx, δy
  double nu_range_rad = 0.02;         // search half-range of δθ
  double friction = -1.0;             // Coulomb μ of the cone; < 0: the task's
  std::array<double, 2> sensor_offset_m = {0.0, 0.0831};  // sensor point − grasp, body frame
  double score_sigma = 1.0;                               // score = −E / (2 score_sigma²)
  int passes = 2;                                         // coordinate passes of the ν search
  int golden_steps = 10;                                  // golden-section steps per coordinate
};

using Options = v1::EnergyOptions;

// The rules of EnergyOptions, one row each, on the resolved options (defaults filled in); the
// rules across fields follow in ParseConfig.
const OptionTable& Rules() {
  static const OptionTable t = {
      PMON_OPTION_GE(skip_s, 0),           PMON_OPTION_GT(duration_s, 0),
      PMON_OPTION_GT(block_s, 0),          PMON_OPTION_GT(sigma_force_n, 0),
      PMON_OPTION_GT(length_scale_m, 0),   PMON_OPTION_GT(sigma_velocity_mps, 0),
      PMON_OPTION_GE(sigma_gap_m, 0),      PMON_OPTION_GE(nu_range_m, 0),
      PMON_OPTION_GE(nu_range_rad, 0),     PMON_OPTION_LE(friction, 2),  // or < 0: the task's
      PMON_OPTION_GT(score_sigma, 0),      PMON_OPTION_IN(passes, 0, 10),
      PMON_OPTION_IN(golden_steps, 1, 60),
  };
  return t;
}

Options ToOptions(const EnergyConfig& c) {
  Options o;
  o.set_skip_s(c.skip_s);
  o.set_duration_s(c.duration_s);
  o.set_block_s(c.block_s);
  o.set_sigma_force_n(c.sigma_force_n);
  o.set_length_scale_m(c.length_scale_m);
  o.set_sigma_velocity_mps(c.sigma_velocity_mps);
  o.set_sigma_gap_m(c.sigma_gap_m);
  o.set_nu_range_m(c.nu_range_m);
  o.set_nu_range_rad(c.nu_range_rad);
  o.set_friction(c.friction);
  for (double v : c.sensor_offset_m) o.add_sensor_offset_m(v);
  o.set_score_sigma(c.score_sigma);
  o.set_passes(c.passes);
  o.set_golden_steps(c.golden_steps);
  return o;
}

absl::StatusOr<EnergyConfig> ParseConfig(std::string_view text) {
  PMON_ASSIGN_OR_RETURN(
      Options o, ParseOptionsOver<Options>(text, "energy", ToOptions(EnergyConfig{}), Rules()));
  if (o.sensor_offset_m_size() != 2) {
    return InvalidOption("energy", "sensor_offset_m",
                         std::to_string(o.sensor_offset_m_size()) + " numbers",
                         "an array of two numbers [dx, dy]");
  }
  EnergyConfig c;
  c.skip_s = o.skip_s();
  c.duration_s = o.duration_s();
  c.block_s = o.block_s();
  c.sigma_force_n = o.sigma_force_n();
  c.length_scale_m = o.length_scale_m();
  c.sigma_velocity_mps = o.sigma_velocity_mps();
  c.sigma_gap_m = o.sigma_gap_m();
  c.nu_range_m = o.nu_range_m();
  c.nu_range_rad = o.nu_range_rad();
  c.friction = o.friction();
  c.sensor_offset_m = {o.sensor_offset_m(0), o.sensor_offset_m(1)};
  c.score_sigma = o.score_sigma();
  c.passes = o.passes();
  c.golden_steps = o.golden_steps();
  if (!std::isfinite(c.sensor_offset_m[0]) || !std::isfinite(c.sensor_offset_m[1]) ||
      std::hypot(c.sensor_offset_m[0], c.sensor_offset_m[1]) > 1.0) {
    return InvalidField("energy.sensor_offset_m", MessageToJson(o),
                        "finite, within 1 m of the grasp");
  }
  if (!std::isfinite(c.friction)) return InvalidField("energy.friction", c.friction, "finite");
  if (c.block_s > c.duration_s) {
    return InvalidField("energy.block_s", c.block_s,
                        "<= duration_s (" + std::to_string(c.duration_s) + ")");
  }
  if (c.duration_s / c.block_s > kMaxBlocks) {
    return InvalidField("energy.duration_s", c.duration_s,
                        "duration_s / block_s <= " + std::to_string(kMaxBlocks));
  }
  if (c.skip_s + c.duration_s > 10.0) {
    return InvalidField("energy.duration_s", c.duration_s, "skip_s + duration_s <= 10 s");
  }
  return c;
}

// One block mean of the window after the onset.
struct Block {
  Pose pose;
  double vx, vy, wz;  // twist of the workpiece's body origin, task frame
  double fx, fy, mo;  // force on the tool and the moment about the body origin, task frame
};

// Exact non-negative least squares for ≤ kMaxGenerators 3-vectors by enumerating the active sets
// of size ≤ 3 (the cone in R³ is generated by at most 3 of them at the optimum). Returns the
// squared residual ‖w − G λ‖², λ ≥ 0.
double ConeResidual(const std::array<double, 3>& w,
                    const std::array<std::array<double, 3>, kMaxGenerators>& g, int n) {
  double best = w[0] * w[0] + w[1] * w[1] + w[2] * w[2];
  auto dot = [](const std::array<double, 3>& a, const std::array<double, 3>& b) {
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
  };
  const double ww = best;
  // Size 1.
  for (int i = 0; i < n; ++i) {
    const double gg = dot(g[i], g[i]), gw = dot(g[i], w);
    if (gg < kSingularPivot || gw <= 0) continue;
    best = std::min(best, ww - gw * gw / gg);
  }
  // Size 2.
  for (int i = 0; i < n; ++i) {
    for (int j = i + 1; j < n; ++j) {
      const double a = dot(g[i], g[i]), b = dot(g[i], g[j]), d = dot(g[j], g[j]);
      const double det = a * d - b * b;
      if (det < kSingularPivot * std::max(1.0, a * d)) continue;
      const double r1 = dot(g[i], w), r2 = dot(g[j], w);
      const double l1 = (d * r1 - b * r2) / det, l2 = (a * r2 - b * r1) / det;
      if (l1 < 0 || l2 < 0) continue;
      best = std::min(best, std::max(0.0, ww - (l1 * r1 + l2 * r2)));
    }
  }
  // Size 3: a 3×3 system; λ = G⁻¹ w when G is invertible (residual 0 if λ ≥ 0).
  for (int i = 0; i < n; ++i) {
    for (int j = i + 1; j < n; ++j) {
      for (int k = j + 1; k < n; ++k) {
        const auto &A = g[i], &B = g[j], &C = g[k];
        // det [A B C] (columns).
        const double det = A[0] * (B[1] * C[2] - B[2] * C[1]) - B[0] * (A[1] * C[2] - A[2] * C[1]) +
                           C[0] * (A[1] * B[2] - A[2] * B[1]);
        if (std::abs(det) < kSingularPivot) continue;
        auto det_with = [&](const std::array<double, 3>& a, const std::array<double, 3>& b,
                            const std::array<double, 3>& c) {
          return a[0] * (b[1] * c[2] - b[2] * c[1]) - b[0] * (a[1] * c[2] - a[2] * c[1]) +
                 c[0] * (a[1] * b[2] - a[2] * b[1]);
        };
        const double l1 = det_with(w, B, C) / det, l2 = det_with(A, w, C) / det,
                     l3 = det_with(A, B, w) / det;
        if (l1 >= 0 && l2 >= 0 && l3 >= 0) return 0.0;
      }
    }
  }
  return best;
}

class EnergyMonitor final : public MonitorPlugin {
 public:
  PluginInfo Info() const override {
    return {"energy", "1.0.0",
            "Contact-formation energy error (Dutre, Bruyninckx & De Schutter 1996): wrench, pose, "
            "twist and task geometry; no training",
            kNeedsWrench | kNeedsMotion | kNeedsGeometry, false};
  }

  absl::Status Configure(std::string_view json, const TaskModel& task) override {
    PMON_ASSIGN_OR_RETURN(EnergyConfig c, ParseConfig(json));
    const Vec2 grasp = {task.proto().workpiece().grasp().x(), task.proto().workpiece().grasp().y()};
    PMON_ASSIGN_OR_RETURN(geometry::TaskGeometry g,
                          geometry::TaskGeometry::FromTask(task, {grasp.x + c.sensor_offset_m[0],
                                                                 grasp.y + c.sensor_offset_m[1]}));
    if (g.max_contacts() > kMaxContacts) {
      return InvalidField("task.states.contacts", g.max_contacts(),
                          "<= " + std::to_string(kMaxContacts) + " contacts per state");
    }
    config_ = c;
    geometry_ = std::move(g);
    task_ = &task;
    mu_ = c.friction >= 0 ? c.friction : geometry_.friction();
    return absl::OkStatus();
  }

  absl::StatusOr<TrainReport> Train(const TrainingSet&) override {
    TrainReport r;
    r.summary = "energy: model-based, nothing to train";
    return r;
  }

  bool trained() const override { return task_ != nullptr; }

  RecognizeCode Recognize(const EventWindow& window, std::span<const int> admissible,
                          Recognition& out) const override {
    const auto t0 = std::chrono::steady_clock::now();
    if (RecognizeCode c = CheckRecognizeInput(window, admissible, out, task_->num_events(), -1);
        c != RecognizeCode::kOk)
      return c;
    if (!(window.sample_rate_hz > 0)) return RecognizeCode::kBadInput;
    const double rate = window.sample_rate_hz;
    const int skip = static_cast<int>(std::lround(config_.skip_s * rate));
    const int per_block = std::max(1, static_cast<int>(std::lround(config_.block_s * rate)));
    const int blocks =
        std::max(1, static_cast<int>(std::lround(config_.duration_s * rate)) / per_block);
    const int first = window.onset_index + skip;
    if (window.onset_index < 0 || blocks > kMaxBlocks ||
        first + blocks * per_block > static_cast<int>(window.samples.size())) {
      return RecognizeCode::kBadInput;
    }
    std::array<Block, kMaxBlocks> b;
    const Vec2 sensor = geometry_.sensor();
    for (int k = 0; k < blocks; ++k) {
      double acc[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
      for (int i = 0; i < per_block; ++i) {
        const Sample& s = window.samples[first + k * per_block + i];
        const double v[9] = {s.motion[kPx], s.motion[kPy], s.motion[kPtheta],
                             s.motion[kVx], s.motion[kVy], s.motion[kWz],
                             s.wrench[kFx], s.wrench[kFy], s.wrench[kTz]};
        for (int q = 0; q < 9; ++q) {
          if (!std::isfinite(v[q])) return RecognizeCode::kBadInput;
          acc[q] += v[q];
        }
      }
      for (double& a : acc) a /= per_block;
      Block& bk = b[k];
      bk.pose = {acc[0], acc[1], acc[2]};
      bk.vx = acc[3];
      bk.vy = acc[4];
      bk.wz = acc[5];
      bk.fx = acc[6];
      bk.fy = acc[7];
      // Moment about the body origin o: M_o = M_s + (s − o) × F.
      const Vec2 s = geometry::ToTask(bk.pose, sensor);
      bk.mo = acc[8] + Cross({s.x - bk.pose.x, s.y - bk.pose.y}, {bk.fx, bk.fy});
    }
    for (std::size_t i = 0; i < admissible.size(); ++i) {
      const double err =
          MinimisedError(task_->event_to(admissible[i]), std::span(b.data(), blocks));
      out.log_scores[i] =
          std::isfinite(err) ? -err / (2 * config_.score_sigma * config_.score_sigma) : kNegInf;
    }
    return FinishRecognition(admissible, t0, out);
  }

  // E(ν) for formation `state` (see docs/energy.md), mean over blocks, plus the prior on ν.
  double Error(int state, std::span<const Block> blocks, const double nu[3]) const {
    const auto contacts = geometry_.contacts(state);
    const int nc = static_cast<int>(contacts.size());
    const double L = config_.length_scale_m;
    const double sf2 = config_.sigma_force_n * config_.sigma_force_n;
    const double sv2 = config_.sigma_velocity_mps * config_.sigma_velocity_mps;
    const double sg2 = config_.sigma_gap_m * config_.sigma_gap_m;
    double total = 0;
    std::array<std::array<double, 3>, kMaxGenerators> gen;
    for (const Block& bk : blocks) {
      const Pose p = {bk.pose.x + nu[0], bk.pose.y + nu[1], bk.pose.theta + nu[2]};
      const Vec2 o = {bk.pose.x, bk.pose.y};
      int ng = 0;
      double kin = 0, gap = 0;
      for (int c = 0; c < nc; ++c) {
        const geometry::PlacedContact pc = geometry::Place(contacts[c], p);
        const Vec2 r = {pc.point.x - o.x, pc.point.y - o.y};
        // Cone edges n ± μ t (one generator n when μ = 0), as (fx, fy, m_o / L).
        const int edges = mu_ > 0 ? 2 : 1;
        for (int s = 0; s < edges; ++s) {
          const double sign = s == 0 ? 1.0 : -1.0;
          const Vec2 f = {pc.normal.x + sign * mu_ * pc.tangent.x,
                          pc.normal.y + sign * mu_ * pc.tangent.y};
          gen[ng++] = {f.x, f.y, Cross(r, f) / L};
        }
        // Velocity of the contact point along the normal: v_o + ω × r.
        const geometry::Twist vp = geometry::ShiftTwist({bk.vx, bk.vy, bk.wz}, r);
        const double vn = Dot({vp.vx, vp.vy}, pc.normal);
        kin += vn * vn;
        gap += pc.gap * pc.gap + pc.overhang * pc.overhang;
      }
      const double res = ConeResidual({bk.fx, bk.fy, bk.mo / L}, gen, ng);
      total += res / sf2 + kin / sv2 + (config_.sigma_gap_m > 0 ? gap / sg2 : 0.0);
    }
    double e = total / static_cast<double>(blocks.size());
    const double prior[3] = {config_.nu_range_m, config_.nu_range_m, config_.nu_range_rad};
    for (int q = 0; q < 3; ++q) {
      if (prior[q] > 0) {
        const double z = nu[q] / (0.5 * prior[q]);  // ν within the range is ≤ 2σ of its prior
        e += z * z;
      }
    }
    return e;
  }

  double MinimisedError(int state, std::span<const Block> blocks) const {
    double nu[3] = {0, 0, 0};
    double best = Error(state, blocks, nu);
    if (geometry_.contacts(state).empty()) return best;  // free space: ν does not enter
    const double range[3] = {config_.nu_range_m, config_.nu_range_m, config_.nu_range_rad};
    for (int pass = 0; pass < config_.passes; ++pass) {
      for (int q = 0; q < 3; ++q) {
        if (range[q] <= 0) continue;
        double lo = -range[q], hi = range[q];
        double x1 = hi - kGolden * (hi - lo), x2 = lo + kGolden * (hi - lo);
        double t[3] = {nu[0], nu[1], nu[2]};
        t[q] = x1;
        double f1 = Error(state, blocks, t);
        t[q] = x2;
        double f2 = Error(state, blocks, t);
        for (int it = 0; it < config_.golden_steps; ++it) {
          if (f1 < f2) {
            hi = x2;
            x2 = x1;
            f2 = f1;
            x1 = hi - kGolden * (hi - lo);
            t[q] = x1;
            f1 = Error(state, blocks, t);
          } else {
            lo = x1;
            x1 = x2;
            f1 = f2;
            x2 = lo + kGolden * (hi - lo);
            t[q] = x2;
            f2 = Error(state, blocks, t);
          }
        }
        const double xq = f1 < f2 ? x1 : x2, fq = std::min(f1, f2);
        if (fq < best) {  // keep the current ν unless the bracket found better
          best = fq;
          nu[q] = xq;
        }
      }
    }
    return best;
  }

  absl::StatusOr<std::string> SaveModel() const override {
    Json j;
    j["config"] = Json::parse(MessageToJson(ToOptions(config_)));
    j["task"] = task_->name();
    j["events"] = task_->num_events();
    return WrapModelBlob(kKind, kPayloadVersion, j.dump());
  }

  absl::Status LoadModel(std::string_view bytes) override {
    PMON_ASSIGN_OR_RETURN(std::string_view payload, UnwrapModelBlob(bytes, kKind, kPayloadVersion));
    const Json j = Json::parse(payload, nullptr, false);
    if (j.is_discarded() || !j.is_object() || !j.contains("config") || !j.contains("task") ||
        !j.contains("events")) {
      return absl::DataLossError("energy model: payload lacks config/task/events");
    }
    if (j["task"] != task_->name() || j["events"] != task_->num_events()) {
      return InvalidField("model.task", j["task"].dump(), "the configured task " + task_->name());
    }
    PMON_ASSIGN_OR_RETURN(EnergyConfig c, ParseConfig(j["config"].dump()));
    const Vec2 grasp = geometry_.grasp();
    PMON_ASSIGN_OR_RETURN(geometry::TaskGeometry g, geometry::TaskGeometry::FromTask(
                                                       *task_, {grasp.x + c.sensor_offset_m[0],
                                                                grasp.y + c.sensor_offset_m[1]}));
    config_ = c;
    geometry_ = std::move(g);
    mu_ = c.friction >= 0 ? c.friction : geometry_.friction();
    return absl::OkStatus();
  }

 private:
  EnergyConfig config_;
  geometry::TaskGeometry geometry_;
  const TaskModel* task_ = nullptr;
  double mu_ = 0;
};

std::unique_ptr<MonitorPlugin> CreateEnergyMonitor() { return std::make_unique<EnergyMonitor>(); }

}  // namespace
}  // namespace pmon::energy

PMON_EXPORT_MONITOR(pmon::energy::CreateEnergyMonitor)
