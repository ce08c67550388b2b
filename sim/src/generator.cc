#include "pmon/sim/generator.h"

#include <time.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <mutex>
#include <random>
#include <thread>

#include "pmon/framework/status.h"
#include "pmon/geometry/transfer.h"

namespace pmon::sim {
namespace {

std::uint64_t Mix(std::uint64_t x) {  // splitmix64
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

double ThreadCpuSeconds() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

constexpr double kSlideSettleS = 0.7;  // press, then as long again to get up to sliding speed

// Collision fault: the unmodelled box goes kObstacleGap (scenario) ahead of the workpiece vertex
// that leads in the commanded motion (the vertex whose velocity under the twist v points furthest
// along its own direction of travel, i.e. the fastest one projected on the mean motion), so the
// part meets it after that much travel, before or instead of the planned contact. A primitive
// without motion: under the lowest vertex.
absl::Status PlaceObstacleAhead(Cell& cell, const Twist& v, const pmon::v1::ScenarioParameters& p) {
  const auto it = p.extra().find(kObstacleGap);
  const double gap = it == p.extra().end() ? kDefaultObstacleGap : it->second;
  const auto& wp = cell.task().proto().workpiece();
  const Pose pose = cell.workpiece_pose();
  const double c = std::cos(pose.theta), s = std::sin(pose.theta);
  const double gx = pose.x + c * wp.grasp().x() - s * wp.grasp().y();
  const double gy = pose.y + s * wp.grasp().x() + c * wp.grasp().y();
  double best = -1, bx = 0, by = 0, dx = 0, dy = 0;
  for (const auto& vt : wp.vertices()) {
    const double px = pose.x + c * vt.p().x() - s * vt.p().y();
    const double py = pose.y + s * vt.p().x() + c * vt.p().y();
    const double ux = v.vx - v.wz * (py - gy), uy = v.vy + v.wz * (px - gx);  // vertex velocity
    const double sp = std::hypot(ux, uy);
    if (sp <= 0) continue;
    // Lead along the vertex's own travel: how far ahead of the other vertices it is.
    double lead = 0;
    for (const auto& o : wp.vertices()) {
      const double ox = pose.x + c * o.p().x() - s * o.p().y();
      const double oy = pose.y + s * o.p().x() + c * o.p().y();
      lead = std::min(lead, ((px - ox) * ux + (py - oy) * uy) / sp);
    }
    const double score = sp * (1.0 + 100.0 * lead);  // lead ≤ 0; 0 for a leading vertex
    if (score > best) {
      best = score;
      bx = px;
      by = py;
      dx = ux / sp;
      dy = uy / sp;
    }
  }
  if (best < 0) {
    // A primitive that commands no motion (the part is released or left to settle): the box goes
    // under the lowest vertex, where gravity takes the part.
    best = 0;
    dx = 0;
    dy = -1;
    by = 1e9;
    for (const auto& vt : wp.vertices()) {
      const double py = pose.y + s * vt.p().x() + c * vt.p().y();
      if (py < by) {
        by = py;
        bx = pose.x + c * vt.p().x() - s * vt.p().y();
      }
    }
  }
  const double r = gap + kObstacleHalfSideM;
  return cell.PlaceObstacle({bx + r * dx, by + r * dy});
}

}  // namespace

pmon::v1::ScenarioParameters DrawScenario(const GeneratorOptions& o, int event, int index,
                                          int attempt) {
  const std::uint64_t s =
      Mix(Mix(Mix(o.seed) ^ static_cast<std::uint64_t>(event + 1)) ^
          (static_cast<std::uint64_t>(index) << 20) ^ static_cast<std::uint64_t>(attempt));
  std::mt19937_64 rng(s);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  auto in = [&](const Range& r) { return r.lo + (r.hi - r.lo) * u(rng); };
  pmon::v1::ScenarioParameters p;
  p.set_seed(s);
  const double sign = (index % 2 == 0) ? 1.0 : -1.0;
  p.set_approach_angle_rad(sign * o.approach_angle_rad + o.angle_jitter_rad * (2 * u(rng) - 1));
  p.set_speed_scale(in(o.speed));
  p.set_friction(in(o.friction));
  p.set_stiffness_scale(in(o.stiffness));
  p.set_noise_scale(o.noise_scale);
  (*p.mutable_extra())["attempt"] = attempt;
  // Drawn after the nominal parameters, so a faulty example shares them with the nominal one of
  // the same seed, event, index and attempt.
  auto& x = *p.mutable_extra();
  const auto& f = o.fault_ranges;
  switch (o.fault) {
    case PhysicalFault::kNone: break;
    case PhysicalFault::kJam: x[kJamFriction] = in(f.jam_friction); break;
    case PhysicalFault::kMisgrasp:
      x[kMisgraspAngle] = sign * in(f.misgrasp_angle_rad);
      x[kMisgraspOffset] = f.misgrasp_offset_m.lo +
                           (f.misgrasp_offset_m.hi - f.misgrasp_offset_m.lo) * u(rng);
      break;
    case PhysicalFault::kSlip:
      x[kSlipForce] = in(f.slip_force_n);
      x[kSlipTorque] = in(f.slip_torque_nm);
      break;
    case PhysicalFault::kCollision: x[kObstacleGap] = in(f.obstacle_gap_m); break;
  }
  return p;
}

absl::StatusOr<pmon::v1::EventExample> RunExample(Cell& cell, int event,
                                                  const pmon::v1::ScenarioParameters& params,
                                                  const GeneratorOptions& o, std::string* reason,
                                                  double* simulated_s) {
  const TaskModel& task = cell.task();
  const auto& ev = task.event(event);
  const auto& prim = ev.primitive();
  const int from = task.event_from(event), to = task.event_to(event);
  PMON_RETURN_IF_ERROR(cell.Reset(geometry::PrimitiveStartPose(task, event), params));
  const PhysicalFault fault = cell.options().fault;
  const bool faulty = fault != PhysicalFault::kNone;
  if (!faulty && cell.contact_state() != from) {
    *reason = "reset";
    return absl::FailedPreconditionError("start pose is not in the source state");
  }
  const double rate = cell.options().sensor_hz;
  // Hold: press into the source state's contacts.
  const Vec2 dir = geometry::PressDirection(cell.mapper(), task, from, geometry::PrimitiveStartPose(task, event));
  PMON_RETURN_IF_ERROR(cell.SetCartesianVelocity({o.press * dir.x, o.press * dir.y, 0.0}));
  std::vector<Sample> samples;
  samples.reserve(
      static_cast<std::size_t>(
          (o.hold_s + (prim.timeout_s() > 0 ? prim.timeout_s() : 5.0) + o.post_s) * rate) +
      8);
  const auto hold_n = static_cast<std::int64_t>(std::lround(o.hold_s * rate));
  for (std::int64_t i = 0; i < hold_n; ++i) {
    samples.push_back(cell.StepToNextSample());
    if (auto e = cell.TakeEvent(); e && !faulty) {
      *reason = "hold:" + (e->to >= 0 ? task.state(e->to).name() : std::string("?"));
      *simulated_s += cell.time_s();
      return absl::AbortedError("attempt dropped: " + *reason);
    }
  }
  const double t_start = cell.time_s();
  const double a = params.approach_angle_rad(), k = params.speed_scale();
  Twist v;
  v.vx = k * (std::cos(a) * prim.vx() - std::sin(a) * prim.vy());
  v.vy = k * (std::sin(a) * prim.vx() + std::cos(a) * prim.vy());
  v.wz = k * prim.wz();
  PMON_RETURN_IF_ERROR(cell.SetCartesianVelocity(v));
  if (fault == PhysicalFault::kCollision) PMON_RETURN_IF_ERROR(PlaceObstacleAhead(cell, v, params));
  const int pre = static_cast<int>(std::ceil(o.pre_s * rate));
  const int post = static_cast<int>(std::ceil(o.post_s * rate));
  const double timeout = prim.timeout_s() > 0 ? prim.timeout_s() : 5.0;
  const auto unknown_limit = static_cast<std::int64_t>(kUnknownLimitS * cell.options().physics_hz);
  std::int64_t onset = -1;
  int labelled_to = -1;
  while (true) {
    samples.push_back(cell.StepToNextSample());
    if (onset < 0 && faulty) {
      // The first sign of anything: a labelled event, an impact on the obstacle, or a contact set
      // the task does not know that lasts (onset where it began).
      std::int64_t at = -1;
      if (auto e = cell.TakeEvent()) {
        at = e->onset_step;
        labelled_to = e->to;
      } else if (cell.obstacle_contact()) {
        at = cell.step_count();
      } else if (cell.unknown_steps() > unknown_limit) {
        at = cell.step_count() - cell.unknown_steps();
      } else if (cell.time_s() - t_start > timeout) {
        *reason = "timeout";
        break;
      }
      if (at >= 0) {
        onset = at / cell.steps_per_sample();
        if (onset < pre || onset < hold_n) {
          *reason = "early";
          break;
        }
      }
    } else if (onset < 0) {
      if (auto e = cell.TakeEvent()) {
        if (e->to != to) {
          *reason = "wrong:" + (e->to >= 0 ? task.state(e->to).name() : std::string("?"));
          break;
        }
        onset = e->onset_step / cell.steps_per_sample();
        if (onset < pre) {
          *reason = "early";
          break;
        }
      } else if (cell.unknown_steps() > unknown_limit) {
        *reason = "unknown";
        break;
      } else if (cell.time_s() - t_start > timeout) {
        *reason = "timeout";
        break;
      }
    } else if (static_cast<std::int64_t>(samples.size()) >= onset + post) {
      break;
    }
  }
  *simulated_s += cell.time_s();
  if (onset < 0 || static_cast<std::int64_t>(samples.size()) < onset + post) {
    if (reason->empty()) *reason = "short";
    return absl::AbortedError("attempt dropped: " + *reason);
  }
  // First recorded sample: the reset (record_hold) or pre samples before the onset.
  const std::int64_t first = o.record_hold ? 0 : onset - pre;
  pmon::v1::EventExample ex;
  ex.set_event(ev.name());
  ex.set_from_state(task.state(from).name());
  if (!faulty) {
    ex.set_to_state(task.state(to).name());
  } else {
    ex.set_fault(std::string(PhysicalFaultName(fault)));
    if (labelled_to >= 0) ex.set_to_state(task.state(labelled_to).name());
  }
  ex.set_onset_index(static_cast<int>(onset - first));
  if (hold_n > first) ex.set_motion_start_index(static_cast<int>(hold_n - first));
  *ex.mutable_scenario() = params;
  auto* b = ex.mutable_samples();
  b->set_frame_id(task.proto().wrench_frame());  // the sensor frame (docs/frames.md)
  AppendSamples(std::span<const Sample>(samples.data() + first, onset + post - first), b);
  return ex;
}

absl::StatusOr<Dataset> GenerateDataset(const TaskModel& task, const GeneratorOptions& o,
                                        GenerationReport* report) {
  if (o.examples_per_event < 1) {
    return InvalidField("examples_per_event", o.examples_per_event, ">= 1");
  }
  if (o.pre_s < 0.5) return InvalidField("pre_s", o.pre_s, ">= 0.5 s");
  if (o.post_s * o.cell.sensor_hz < 256) return InvalidField("post_s", o.post_s, ">= 256 samples");
  if (o.threads < 1) return InvalidField("threads", o.threads, ">= 1");
  for (auto* r : {&o.speed, &o.friction, &o.stiffness}) {
    if (!(r->lo > 0 && r->hi >= r->lo)) return InvalidField("range", r->lo, "0 < lo <= hi");
  }
  std::vector<int> events = o.events;
  if (events.empty()) {
    for (int k = 0; k < task.num_events(); ++k) events.push_back(k);
  }
  for (int k : events) {
    if (k < 0 || k >= task.num_events()) return InvalidField("events", k, "an event index");
  }
  struct Job {
    int event, index;
  };
  std::vector<Job> jobs;
  for (int i = 0; i < o.examples_per_event; ++i)
    for (int k : events) jobs.push_back({k, i});
  std::vector<std::optional<pmon::v1::EventExample>> results(jobs.size());
  GenerationReport rep;
  rep.per_event.resize(task.num_events());
  std::mutex mu;
  std::atomic<std::size_t> next{0};
  int done = 0;
  absl::Status first_error;
  const auto t0 = std::chrono::steady_clock::now();
  auto worker = [&]() {
    const double cpu0 = ThreadCpuSeconds();
    CellOptions co = o.cell;
    co.fault = o.fault;
    auto cell_or = Cell::Create(task, DrawScenario(o, 0, 0, 0), co);
    if (!cell_or.ok()) {
      std::lock_guard<std::mutex> l(mu);
      first_error = cell_or.status();
      return;
    }
    Cell& cell = **cell_or;
    double sim_s = 0;
    for (std::size_t j = next++; j < jobs.size(); j = next++) {
      const Job job = jobs[j];
      EventReport er;
      for (int attempt = 0; attempt < o.max_attempts; ++attempt) {
        const auto params = DrawScenario(o, job.event, job.index, attempt);
        std::string reason;
        auto ex = RunExample(cell, job.event, params, o, &reason, &sim_s);
        ++er.attempts;
        if (ex.ok()) {
          ex->set_id(task.event(job.event).name() + "-" + std::to_string(job.index));
          results[j] = std::move(*ex);
          ++er.examples;
          break;
        }
        if (reason.empty()) {  // a real error (bad pose, bad options): stop
          std::lock_guard<std::mutex> l(mu);
          first_error = ex.status();
          return;
        }
        ++er.dropped[reason];
      }
      std::lock_guard<std::mutex> l(mu);
      auto& pe = rep.per_event[job.event];
      pe.examples += er.examples;
      pe.attempts += er.attempts;
      for (const auto& [r, c] : er.dropped) pe.dropped[r] += c;
      if (er.examples == 0) ++rep.failed_examples;
      ++done;
      if (o.progress) o.progress(done, static_cast<int>(jobs.size()));
    }
    std::lock_guard<std::mutex> l(mu);
    rep.simulated_s += sim_s;
    rep.cpu_s += ThreadCpuSeconds() - cpu0;
  };
  std::vector<std::thread> pool;
  for (int t = 0; t < o.threads; ++t) pool.emplace_back(worker);
  for (auto& t : pool) t.join();
  if (!first_error.ok()) return first_error;
  rep.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  Dataset ds;
  ds.header.set_format(kDatasetFormat);
  ds.header.set_version(1);
  ds.header.set_sample_rate_hz(o.cell.sensor_hz);
  ds.header.set_task(task.name());
  ds.header.set_source("mujoco");
  ds.header.set_description("pmon::sim MuJoCo " + std::string("2.2.2") + " cell, seed " +
                            std::to_string(o.seed) + ", " + std::to_string(o.examples_per_event) +
                            " per event; labels from MuJoCo's contact list");
  for (int k = 0; k < task.num_events(); ++k) ds.header.add_event_names(task.event(k).name());
  // Event order within the dataset: by event, then index.
  for (int k : events) {
    for (std::size_t j = 0; j < jobs.size(); ++j) {
      if (jobs[j].event == k && results[j]) ds.examples.push_back(std::move(*results[j]));
    }
  }
  if (report) *report = std::move(rep);
  return ds;
}

absl::StatusOr<SignalRecord> RecordSliding(const TaskModel& task, const SlidingOptions& o) {
  int event = o.event;
  if (event < 0) {
    for (int k = 0; k < task.num_events() && event < 0; ++k) {
      const auto& st = task.state(task.event_from(k));
      if (st.contacts_size() == 2 && st.contacts(0).surface() == st.contacts(1).surface())
        event = k;
    }
  }
  if (event < 0 || event >= task.num_events()) {
    return InvalidField("sliding.event", event, "an event whose source state slides on a surface");
  }
  pmon::v1::ScenarioParameters params;
  params.set_seed(o.seed);
  params.set_friction(o.friction > 0 ? o.friction : task.proto().friction());
  params.set_stiffness_scale(1.0);
  params.set_speed_scale(1.0);
  params.set_noise_scale(o.noise_scale);
  PMON_ASSIGN_OR_RETURN(auto cell, Cell::Create(task, params, o.cell));
  const Pose start = geometry::PrimitiveStartPose(task, event);
  PMON_RETURN_IF_ERROR(cell->Reset(start, params));
  const int state = task.event_from(event);
  if (cell->contact_state() != state) {
    return absl::FailedPreconditionError("sliding start pose of " + task.event(event).name() +
                                         " is not in state " + task.state(state).name());
  }
  SignalRecord rec;
  rec.frame_id = task.proto().wrench_frame();
  rec.sample_rate_hz = o.cell.sensor_hz;
  const auto n = static_cast<std::int64_t>(o.duration_s * o.cell.sensor_hz);
  rec.samples.reserve(n);
  // Slide away from the slot (−x) at constant speed: a turn-around would flip the friction moment
  // and tip the flat tip onto one corner (a real event, not sliding). The first kSlideSettleS
  // (press, then start sliding) are not recorded: the calibration is of steady sliding.
  PMON_RETURN_IF_ERROR(cell->SetCartesianVelocity({0.0, -o.press, 0.0}));
  const auto settle = static_cast<std::int64_t>(kSlideSettleS * o.cell.sensor_hz);
  for (std::int64_t i = 0; i < 2 * settle; ++i) {
    if (i == settle) PMON_RETURN_IF_ERROR(cell->SetCartesianVelocity({-o.speed, -o.press, 0.0}));
    cell->StepToNextSample();
  }
  for (std::int64_t i = 0; i < n; ++i) {
    rec.samples.push_back(cell->StepToNextSample());
    if (cell->contact_state() != state) {
      const int now = cell->contact_state();
      return absl::FailedPreconditionError(
          "sliding left state " + task.state(state).name() + " for " +
          (now >= 0 ? task.state(now).name() : std::string("an unknown contact set")) +
          " at t = " + std::to_string(cell->time_s()) + " s");
    }
  }
  return rec;
}

}  // namespace pmon::sim
