#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "pmon/framework/dataset.h"
#include "pmon/framework/event_detector.h"
#include "pmon/sim/cell.h"
#include "pmon/sim/chain.h"
#include "pmon/sim/generator.h"
#include "hand_poses.h"

namespace pmon::sim {
namespace {

using geometry::testing::HandPoses;

const std::string kTaskFile = std::string(PMON_SOURCE_DIR) + "/tasks/l_shape_planar.textproto";

const TaskModel& Task() {
  static const TaskModel* t = [] {
    auto m = TaskModel::FromTextFile(kTaskFile);
    EXPECT_TRUE(m.ok()) << m.status();
    return new TaskModel(*m);
  }();
  return *t;
}

pmon::v1::ScenarioParameters Nominal(std::uint64_t seed = 1) {
  pmon::v1::ScenarioParameters p;
  p.set_seed(seed);
  p.set_friction(0.3);
  p.set_stiffness_scale(1.0);
  p.set_speed_scale(1.0);
  p.set_noise_scale(1.0);
  return p;
}

TEST(CellTest, LabelsFromMuJoCoContactsOnHandCheckedPoses) {
  auto cell = Cell::Create(Task(), Nominal());
  ASSERT_TRUE(cell.ok()) << cell.status();
  for (const auto& h : HandPoses()) {
    ASSERT_TRUE((*cell)->Reset(h.pose, Nominal()).ok()) << h.state;
    EXPECT_EQ((*cell)->raw_contacts(), h.contacts) << h.state;
    EXPECT_EQ((*cell)->contact_state(), Task().StateIndex(h.state)) << h.state;
  }
}

TEST(CellTest, FreeFallOntoTheTopIsLabelledAtTheImpact) {
  auto cell = Cell::Create(Task(), Nominal());
  ASSERT_TRUE(cell.ok());
  ASSERT_TRUE((*cell)->Reset({-0.06, 0.004, 0.0}, Nominal()).ok());
  ASSERT_TRUE((*cell)->SetCartesianVelocity({0.0, -0.02, 0.0}).ok());
  std::optional<LabelledEvent> ev;
  double fy_before = 0, fy_after = 0;
  for (int i = 0; i < 500 && !ev; ++i) {
    (*cell)->StepToNextSample();
    fy_before = (*cell)->physical_wrench()[1];
    ev = (*cell)->TakeEvent();
  }
  ASSERT_TRUE(ev.has_value());
  EXPECT_EQ(ev->from, Task().StateIndex("g1"));
  EXPECT_EQ(ev->to, Task().StateIndex("g3"));
  // 4 mm at 20 mm/s: the onset is near 0.2 s (the arm needs a few ms to get up to speed).
  EXPECT_GT(ev->onset_s, 0.19);
  EXPECT_LT(ev->onset_s, 0.26);
  for (int i = 0; i < 25; ++i) fy_after = std::max(fy_after, (*cell)->StepToNextSample().wrench[1]);
  EXPECT_GT(fy_after, 5.0) << "the contact force rises after the labelled onset";
  EXPECT_GT(fy_after, fy_before + 4.0);
}

TEST(CellTest, BadCommandsAndPosesAreErrors) {
  auto cell = Cell::Create(Task(), Nominal());
  ASSERT_TRUE(cell.ok());
  EXPECT_EQ((*cell)->SetCartesianVelocity({std::nan(""), 0, 0}).code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ((*cell)->SetCartesianVelocity({1.0, 0, 0}).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_FALSE((*cell)->InWorkspace({1.0, 1.0, 0.0}));
  EXPECT_TRUE((*cell)->InWorkspace({-0.05, 0.03, 0.0}));
  EXPECT_EQ((*cell)->Reset({1.0, 1.0, 0.0}, Nominal()).code(), absl::StatusCode::kOutOfRange);
  auto bad = Nominal();
  bad.set_friction(-1);
  bad.set_noise_scale(-2);
  EXPECT_EQ((*cell)->Reset({-0.05, 0.03, 0.0}, bad).code(), absl::StatusCode::kInvalidArgument);
}

TEST(CellTest, FaultInjectionDropoutSpikeSaturation) {
  auto cell = Cell::Create(Task(), Nominal());
  ASSERT_TRUE(cell.ok());
  (*cell)->faults().dropout_samples = 2;
  EXPECT_TRUE(std::isnan((*cell)->StepToNextSample().wrench[0]));
  EXPECT_TRUE(std::isnan((*cell)->StepToNextSample().wrench[5]));
  EXPECT_FALSE(std::isnan((*cell)->StepToNextSample().wrench[0]));
  (*cell)->faults().spike_n = 50.0;
  EXPECT_GT((*cell)->StepToNextSample().wrench[0], 40.0);
  EXPECT_LT(std::abs((*cell)->StepToNextSample().wrench[0]), 5.0);
  (*cell)->faults().spike_n = 80.0;
  (*cell)->faults().saturate = true;
  (*cell)->faults().saturate_at_n = 20.0;
  EXPECT_DOUBLE_EQ((*cell)->StepToNextSample().wrench[0], 20.0);
}

TEST(GeneratorTest, EveryEventIsReachedAndLabelled) {
  GeneratorOptions o;
  o.examples_per_event = 1;
  o.seed = 11;
  GenerationReport rep;
  auto ds = GenerateDataset(Task(), o, &rep);
  ASSERT_TRUE(ds.ok()) << ds.status();
  ASSERT_EQ(ds->examples.size(), 25u);
  EXPECT_EQ(rep.failed_examples, 0);
  std::set<std::string> seen;
  for (const auto& ex : ds->examples) {
    EXPECT_TRUE(ValidateExample(ex, ds->header).ok()) << ex.id();
    const int k = Task().EventIndex(ex.event());
    ASSERT_GE(k, 0);
    EXPECT_EQ(ex.from_state(), Task().state(Task().event_from(k)).name());
    EXPECT_EQ(ex.to_state(), Task().state(Task().event_to(k)).name());
    EXPECT_EQ(ex.onset_index(), 300);                                // 0.6 s at 500 Hz
    EXPECT_EQ(ex.samples().stamp_ns_size(), 300 + 350);              // + 0.7 s
    EXPECT_EQ(ex.samples().x_size(), ex.samples().stamp_ns_size());  // pose and twist recorded
    EXPECT_NE(ex.scenario().seed(), 0u);
    seen.insert(ex.event());
  }
  EXPECT_EQ(seen.size(), 25u);
}

TEST(GeneratorTest, SameSeedSameDatasetAnyThreadCount) {
  GeneratorOptions o;
  o.examples_per_event = 2;
  o.seed = 5;
  o.events = {0, 7, 13, 21};
  o.threads = 1;
  auto a = GenerateDataset(Task(), o);
  o.threads = 2;
  auto b = GenerateDataset(Task(), o);
  o.seed = 6;
  auto c = GenerateDataset(Task(), o);
  ASSERT_TRUE(a.ok() && b.ok() && c.ok());
  ASSERT_EQ(a->examples.size(), 8u);
  ASSERT_EQ(b->examples.size(), 8u);
  for (std::size_t i = 0; i < a->examples.size(); ++i) {
    EXPECT_EQ(a->examples[i].SerializeAsString(), b->examples[i].SerializeAsString()) << i;
  }
  EXPECT_NE(a->examples[0].SerializeAsString(), c->examples[0].SerializeAsString());
  // The two nominal approach angles alternate by example index.
  EXPECT_GT(a->examples[0].scenario().approach_angle_rad(), 0.0);
  EXPECT_LT(a->examples[1].scenario().approach_angle_rad(), 0.0);
}

TEST(GeneratorTest, BadOptionsNameTheField) {
  GeneratorOptions o;
  o.examples_per_event = 0;
  auto d = GenerateDataset(Task(), o);
  EXPECT_EQ(d.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(d.status().message().find("examples_per_event"), std::string::npos);
  o.examples_per_event = 1;
  o.pre_s = 0.2;
  EXPECT_NE(GenerateDataset(Task(), o).status().message().find("pre_s"), std::string::npos);
}

TEST(GeneratorTest, SlidingRecordStaysInItsStateAndCalibrates) {
  SlidingOptions so;
  so.duration_s = 4.0;
  auto rec = RecordSliding(Task(), so);
  ASSERT_TRUE(rec.ok()) << rec.status();
  ASSERT_EQ(rec->samples.size(), 2000u);
  auto cal = CalibrateDetector(rec->samples, DetectorConfig{});
  ASSERT_TRUE(cal.ok());
  EXPECT_GT(cal->delta_f, 0.0);
  EXPECT_TRUE(std::isfinite(cal->delta_f));
  // Friction: while sliding the tangential force is a sizeable fraction of the normal force.
  double fx = 0, fy = 0;
  for (std::size_t i = 1000; i < 1200; ++i) {
    fx += std::abs(rec->samples[i].wrench[0]);
    fy += rec->samples[i].wrench[1];
  }
  EXPECT_GT(fy / 200, 5.0);
  EXPECT_GT(fx / fy, 0.15);
  EXPECT_LT(fx / fy, 0.45);
}

TEST(GeneratorTest, WindowsPlacedAtTheDetectorsTrigger) {
  // e1 (an impact) and e14 (the drop into the slot): BuildWindows with a WindowPlacement starts
  // each window where the same detector, run over the example from its first sample, triggers —
  // checked by running that detector again — and within the allowed span around the onset.
  GeneratorOptions o;
  o.examples_per_event = 2;
  o.seed = 9;
  o.events = {Task().EventIndex("e1"), Task().EventIndex("e14")};
  auto ds = GenerateDataset(Task(), o);
  ASSERT_TRUE(ds.ok()) << ds.status();
  auto stage = MakeFeatureStage(R"({"type":"spectral"})", 500.0);
  ASSERT_TRUE(stage.ok());
  DetectorConfig dc;
  dc.delta_f = 20.0;
  dc.holdoff_samples = 340;
  WindowPlacement placement;
  placement.detector = &dc;
  int at_onset = -1;
  auto onset = BuildWindows(*ds, Task(), **stage, 0);
  auto trig = BuildWindows(*ds, Task(), **stage, 0, placement, &at_onset);
  ASSERT_TRUE(onset.ok() && trig.ok()) << trig.status();
  EXPECT_EQ(at_onset, 0);  // both events trigger this detector
  ASSERT_EQ(trig->windows.size(), ds->examples.size());
  for (std::size_t i = 0; i < ds->examples.size(); ++i) {
    const auto& e = ds->examples[i];
    const std::vector<Sample> all = ToSamples(e.samples());
    EventDetector d(dc);
    int first = -1;
    const int motion = e.motion_start_index();
    for (int k = 0; k < static_cast<int>(all.size()) && first < 0; ++k) {
      if (k == motion && motion > 0) d.ReleaseHoldoff();
      if (d.Push(all[k]) && k >= e.onset_index() - placement.max_early_samples && k >= motion)
        first = k;
    }
    ASSERT_GE(first, 0) << e.id();
    EXPECT_LE(first, e.onset_index() + placement.max_late_samples) << e.id();
    // The window's first sample is the trigger sample (pretrigger 0).
    EXPECT_EQ(trig->windows[i].window.samples.front().stamp_ns, all[first].stamp_ns) << e.id();
    EXPECT_EQ(onset->windows[i].window.samples.front().stamp_ns, all[e.onset_index()].stamp_ns)
        << e.id();
  }
  // Augmentation: shifted copies of each placed window; an offset the record cannot hold is
  // skipped.
  {
    WindowPlacement aug = placement;
    aug.extra_offsets = {-25, 50, 100000};
    auto w = BuildWindows(*ds, Task(), **stage, 0, aug);
    ASSERT_TRUE(w.ok()) << w.status();
    ASSERT_EQ(w->windows.size(), 3 * ds->examples.size());
    for (std::size_t i = 0; i < ds->examples.size(); ++i) {
      const auto& placed = trig->windows[i].window.samples.front();
      ASSERT_EQ(w->ids[3 * i], ds->examples[i].id());
      EXPECT_EQ(w->ids[3 * i + 1], ds->examples[i].id() + "@-25");
      EXPECT_EQ(w->ids[3 * i + 2], ds->examples[i].id() + "@+50");
      EXPECT_EQ(w->windows[3 * i + 1].window.samples.front().stamp_ns,
                placed.stamp_ns - 25 * 2'000'000LL);
      EXPECT_EQ(w->windows[3 * i + 2].window.samples.front().stamp_ns,
                placed.stamp_ns + 50 * 2'000'000LL);
      EXPECT_EQ(w->windows[3 * i + 2].event, trig->windows[i].event);
    }
  }
  // A trigger too late for the feature stage (e19's second trigger, ~0.4 s after its onset, with
  // 0.7 s recorded after the onset) is not taken: the window stays at the onset, no error.
  {
    GeneratorOptions o19 = o;
    o19.events = {Task().EventIndex("e19")};
    auto d19 = GenerateDataset(Task(), o19);
    ASSERT_TRUE(d19.ok()) << d19.status();
    WindowPlacement late;
    late.detector = &dc;
    late.max_early_samples = -150;  // only triggers from 0.3 s after the onset on
    late.max_late_samples = 10000;
    int kept = -1;
    auto w19 = BuildWindows(*d19, Task(), **stage, 0, late, &kept);
    ASSERT_TRUE(w19.ok()) << w19.status();
    EXPECT_EQ(kept, static_cast<int>(d19->examples.size()));
  }
  // A detector that never triggers keeps every window at its onset.
  DetectorConfig deaf = dc;
  deaf.delta_f = 1e9;
  placement.detector = &deaf;
  auto none = BuildWindows(*ds, Task(), **stage, 0, placement, &at_onset);
  ASSERT_TRUE(none.ok());
  EXPECT_EQ(at_onset, static_cast<int>(ds->examples.size()));
}

TEST(GeneratorTest, RecordHoldKeepsTheResetAndMarksTheMotionStart) {
  // record_hold: the same simulation (same seeds), recorded from the reset on. The samples from
  // 0.6 s before the onset are the ones the default record holds; motion_start_index is the first
  // sample after the hold; a detector that triggers on the reset's transient (ΔF 2 N/s) has that
  // trigger ignored and its window placed after the motion's start.
  GeneratorOptions o;
  o.examples_per_event = 2;
  o.seed = 13;
  o.events = {Task().EventIndex("e5"), Task().EventIndex("e14")};
  GeneratorOptions oh = o;
  oh.record_hold = true;
  auto plain = GenerateDataset(Task(), o);
  auto held = GenerateDataset(Task(), oh);
  ASSERT_TRUE(plain.ok() && held.ok());
  ASSERT_EQ(plain->examples.size(), held->examples.size());
  const int hold_n = static_cast<int>(std::lround(o.hold_s * 500.0));
  DetectorConfig touchy;
  touchy.delta_f = 2.0;
  touchy.holdoff_samples = 340;
  EventDetector det(touchy);
  WindowPlacement placement{&touchy, 10000, 150};
  auto stage = MakeFeatureStage(R"({"type":"spectral"})", 500.0);
  ASSERT_TRUE(stage.ok());
  int ignored_hold_triggers = 0;
  for (std::size_t i = 0; i < held->examples.size(); ++i) {
    const auto& p = plain->examples[i];
    const auto& h = held->examples[i];
    ASSERT_TRUE(ValidateExample(h, held->header).ok()) << h.id();
    EXPECT_EQ(h.motion_start_index(), hold_n) << h.id();
    EXPECT_GT(h.onset_index(), h.motion_start_index()) << h.id();
    EXPECT_GE(h.onset_index(), p.onset_index()) << h.id();
    const int shift = h.onset_index() - p.onset_index();
    ASSERT_EQ(h.samples().stamp_ns_size(), p.samples().stamp_ns_size() + shift) << h.id();
    for (int k = 0; k < p.samples().stamp_ns_size(); k += 37) {
      EXPECT_EQ(h.samples().fy(k + shift), p.samples().fy(k)) << h.id() << " sample " << k;
    }
    const std::vector<Sample> all = ToSamples(h.samples());
    const int k = PlaceWindow(h, all, det, placement, (*stage)->samples_needed());
    ASSERT_GE(k, h.motion_start_index()) << h.id();
    det.Reset();
    for (int j = 0; j < h.motion_start_index(); ++j) ignored_hold_triggers += det.Push(all[j]) ? 1 : 0;
  }
  // The reset's transient does trigger the touchy detector during the hold (else this test would
  // not test the motion start).
  EXPECT_GT(ignored_hold_triggers, 0);
}

TEST(ChainTest, TrajectoryWithTransfersReachesTheGoalInGroundTruth) {
  // The task's trajectory e1 e5 e8 e10 e14 e19 e22, primitive after primitive, a transfer to each
  // start pose in between, MuJoCo's labels as the trigger: every step provokes its event and the
  // part ends in g10, for two friction/stiffness scenarios.
  const TaskModel& task = Task();
  const std::vector<int> plan(task.trajectory().begin(), task.trajectory().end());
  for (const auto& [friction, stiffness] : {std::pair{0.25, 0.8}, std::pair{0.35, 1.25}}) {
    auto params = Nominal(11);
    params.set_friction(friction);
    params.set_stiffness_scale(stiffness);
    auto cell = Cell::Create(task, params);
    ASSERT_TRUE(cell.ok()) << cell.status();
    const Pose start = geometry::PrimitiveStartPose(task, plan.front());
    auto r = RunChain(**cell, plan, start, params, ChainOptions{});
    ASSERT_TRUE(r.ok()) << r.status();
    ASSERT_EQ(r->steps.size(), plan.size()) << r->steps.back().failure;
    for (const auto& s : r->steps) {
      EXPECT_EQ(s.event, s.desired) << task.event(s.desired).name() << ": " << s.failure;
      EXPECT_TRUE(s.transfer_changes.empty()) << task.event(s.desired).name();
    }
    EXPECT_TRUE(r->reached);
    EXPECT_EQ(task.state(r->final_state).name(), "g10");
  }
}

TEST(ChainTest, QuietDetectorOptionStartsEveryPrimitiveWithTheDetectorArmed) {
  // The standalone trial recorder (eval/src/sim_eval_standalone.cc): the demo's detector (ΔF
  // 20 N/s, hold-off 340 samples) on the record of the whole trajectory. With quiet_detector the
  // hold before each primitive lasts until that detector was quiet for quiet_s, as the DEC does:
  // no trigger in the quiet_s before any primitive starts, every step still provokes its event,
  // and every labelled change has a trigger from 0.4 s before its onset (the primitive's start
  // loads the contact) to 0.35 s after. Without it some primitive starts right after a trigger
  // of its transfer's press (measured: the detector is then in its hold-off).
  const TaskModel& task = Task();
  const std::vector<int> plan(task.trajectory().begin(), task.trajectory().end());
  auto params = Nominal(11);
  auto cell = Cell::Create(task, params);
  ASSERT_TRUE(cell.ok()) << cell.status();
  DetectorConfig det;
  det.sample_rate_hz = (*cell)->options().sensor_hz;
  det.delta_f = 20.0;
  det.holdoff_samples = 340;
  struct Run {
    int steps_quiet = 0;  // primitives with no trigger in the quiet_s before their start
    int changes = 0, triggered = 0;
    std::string detail;
  };
  auto run = [&](bool quiet) {
    ChainOptions co;
    if (quiet) co.quiet_detector = det;
    std::vector<Sample> samples;
    std::vector<int> labels;
    co.on_sample = [&](const Sample& s, int state) {
      samples.push_back(s);
      labels.push_back(state);
    };
    Run out;
    auto r = RunChain(**cell, plan, geometry::PrimitiveStartPose(task, plan.front()), params, co);
    EXPECT_TRUE(r.ok() && r->reached)
        << (quiet ? "quiet: " : "plain: ")
        << (r.ok() && !r->steps.empty() ? task.event(r->steps.back().desired).name() + " " +
                                              r->steps.back().failure
                                        : r.status().ToString());
    if (!r.ok()) return out;
    std::vector<double> triggers;  // s since the record's first sample
    EventDetector d(det);
    for (const Sample& s : samples) {
      if (auto t = d.Push(s)) triggers.push_back((t->stamp_ns - samples[0].stamp_ns) * 1e-9);
    }
    const double t0 = (*cell)->time_s() - (samples.back().stamp_ns - samples[0].stamp_ns) * 1e-9;
    for (const ChainStep& st : r->steps) {
      const double start = st.primitive_start_s - t0;
      bool armed = true;
      for (double t : triggers) armed = armed && !(t >= start - co.quiet_s && t < start);
      out.steps_quiet += armed;
      if (!armed) out.detail += " " + task.event(st.desired).name();
    }
    for (std::size_t i = 1; i < labels.size(); ++i) {
      if (labels[i] < 0 || labels[i - 1] < 0 || labels[i] == labels[i - 1]) continue;
      ++out.changes;
      const double onset = (samples[i].stamp_ns - samples[0].stamp_ns) * 1e-9;
      bool hit = false;
      for (double t : triggers) hit = hit || (t - onset >= -0.4 && t - onset <= 0.35);
      out.triggered += hit;
    }
    return out;
  };
  const Run quiet = run(true);
  EXPECT_EQ(quiet.steps_quiet, static_cast<int>(plan.size())) << "not armed at:" << quiet.detail;
  EXPECT_EQ(quiet.changes, static_cast<int>(plan.size()));
  EXPECT_EQ(quiet.triggered, quiet.changes);
  const Run plain = run(false);
  EXPECT_LT(plain.steps_quiet, static_cast<int>(plan.size()));
  ChainOptions bad;
  bad.quiet_s = -1;
  EXPECT_EQ(RunChain(**cell, plan, geometry::PrimitiveStartPose(task, plan.front()), params, bad)
                .status()
                .code(),
            absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace pmon::sim
