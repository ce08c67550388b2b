#include "pmon/sim/pictures.h"

#include <cmath>
#include <cstdio>

#include "pmon/framework/dataset.h"
#include "pmon/framework/event_detector.h"
#include "pmon/framework/status.h"
#include "pmon/geometry/contact_map.h"
#include "pmon/report/plot.h"
#include "pmon/sim/generator.h"

namespace pmon::sim {
namespace {

constexpr int kWindowSamples = 256;  // the HMM's observation (T·W = 4·64 samples)

std::string Fmt(const char* f, double a, double b = 0, double c = 0, double d = 0) {
  char buf[256];
  std::snprintf(buf, sizeof buf, f, a, b, c, d);
  return buf;
}

report::Series Column(const std::string& label, const std::vector<Sample>& s, int axis, double rate,
                      const std::string& color) {
  report::Series out;
  out.label = label;
  out.color = color;
  out.width = 1.0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    out.x.push_back(i / rate);
    out.y.push_back(s[i].wrench[axis]);
  }
  return out;
}

absl::Status EventTraces(const TaskModel& task, const std::filesystem::path& dir,
                         std::uint64_t seed, const std::string& name) {
  const int k = task.EventIndex(name);
  if (k < 0) return absl::OkStatus();
  GeneratorOptions o;
  o.seed = seed;
  PMON_ASSIGN_OR_RETURN(auto cell, Cell::Create(task, DrawScenario(o, k, 0, 0), o.cell));
  absl::StatusOr<pmon::v1::EventExample> ex = absl::UnknownError("no attempt");
  pmon::v1::ScenarioParameters params;
  for (int attempt = 0; attempt < o.max_attempts && !ex.ok(); ++attempt) {
    params = DrawScenario(o, k, 0, attempt);
    std::string reason;
    double sim_s = 0;
    ex = RunExample(*cell, k, params, o, &reason, &sim_s);
  }
  if (!ex.ok()) return ex.status();
  const std::vector<Sample> s = ToSamples(ex->samples());
  const double rate = o.cell.sensor_hz;
  const double t_on = ex->onset_index() / rate;
  report::LinePanel forces;
  forces.title = name + ": " + ex->from_state() + " → " + ex->to_state() + " — forces";
  forces.xlabel = "time (s)";
  forces.ylabel = "force (N)";
  forces.series.push_back(Column("Fx", s, kFx, rate, report::PaletteColor(0)));
  forces.series.push_back(Column("Fy", s, kFy, rate, report::PaletteColor(1)));
  forces.vlines.push_back({t_on, "event (labelled from contacts)", "#000"});
  forces.vlines.push_back({t_on + kWindowSamples / rate, "+256 samples", "#777"});
  report::LinePanel moment;
  moment.title = "torque about the sensor's z axis";
  moment.xlabel = "time (s)";
  moment.ylabel = "tz (N·m)";
  moment.series.push_back(Column("tz", s, kTz, rate, report::PaletteColor(2)));
  moment.vlines = forces.vlines;
  report::Figure f;
  f.title = "Simulated wrist F/T around " + name + ": " + task.event(k).description();
  forces.title += Fmt(" (μ %.2f, speed ×%.2f, approach %+.3f rad)", params.friction(),
                      params.speed_scale(), params.approach_angle_rad());
  f.panels = {forces, moment};
  f.width = 1000;
  return report::WriteSvg(dir / ("sim_traces_" + name + ".svg"), f);
}

// Runs events one after another in one cell, holding (pressing into the reached state) for
// `hold_s` between them, as a discrete event controller would. Stops at the first unexpected
// event. Returns the samples and the onsets (sample index, label).
struct Chain {
  std::vector<Sample> samples;
  std::vector<std::pair<std::int64_t, std::string>> onsets;
};
absl::StatusOr<Chain> RunChain(const TaskModel& task, const std::vector<std::string>& names,
                               std::uint64_t seed) {
  GeneratorOptions o;
  auto params = DrawScenario(o, 0, 0, 0);
  params.set_seed(seed);
  params.set_approach_angle_rad(0);
  params.set_speed_scale(1);
  PMON_ASSIGN_OR_RETURN(auto cell, Cell::Create(task, params, o.cell));
  const int k0 = task.EventIndex(names.front());
  const auto& sp = task.event(k0).primitive().start_pose();
  PMON_RETURN_IF_ERROR(cell->Reset({sp.x(), sp.y(), sp.theta()}, params));
  Chain c;
  const double rate = o.cell.sensor_hz;
  auto hold = [&](double seconds) -> bool {
    const Vec2 d =
        geometry::PressDirection(cell->mapper(), task, cell->contact_state(), cell->workpiece_pose());
    (void)cell->SetCartesianVelocity({o.press * d.x, o.press * d.y, 0});
    for (int i = 0; i < seconds * rate; ++i) {
      c.samples.push_back(cell->StepToNextSample());
      if (cell->TakeEvent()) return false;
    }
    return true;
  };
  if (!hold(1.0)) return c;
  for (const auto& name : names) {
    const int k = task.EventIndex(name);
    if (k < 0 || cell->contact_state() != task.event_from(k)) break;
    const auto& p = task.event(k).primitive();
    PMON_RETURN_IF_ERROR(cell->SetCartesianVelocity({p.vx(), p.vy(), p.wz()}));
    std::optional<LabelledEvent> ev;
    for (int i = 0; i < p.timeout_s() * rate && !ev; ++i) {
      c.samples.push_back(cell->StepToNextSample());
      ev = cell->TakeEvent();
    }
    if (!ev || ev->to != task.event_to(k)) break;
    c.onsets.push_back({ev->onset_step / cell->steps_per_sample(), name});
    if (!hold(1.2)) break;
  }
  return c;
}

absl::Status SequencePicture(const TaskModel& task, const std::filesystem::path& dir,
                             std::uint64_t seed) {
  PMON_ASSIGN_OR_RETURN(Chain c, RunChain(task, {"e1", "e5", "e8", "e10"}, seed));
  const double rate = 500.0;
  report::LinePanel forces;
  forces.title = "forces: the assembly's first events in one run (labels from MuJoCo's contacts)";
  forces.xlabel = "time (s)";
  forces.ylabel = "force (N)";
  forces.series.push_back(Column("Fx", c.samples, kFx, rate, report::PaletteColor(0)));
  forces.series.push_back(Column("Fy", c.samples, kFy, rate, report::PaletteColor(1)));
  for (const auto& [i, name] : c.onsets) forces.vlines.push_back({i / rate, name, "#000"});
  std::vector<double> fy, fx;
  for (const auto& s : c.samples) {
    fy.push_back(s.wrench[kFy]);
    fx.push_back(s.wrench[kFx]);
  }
  report::HeatPanel sy = report::Spectrogram(fy, rate, 64, 8);
  sy.title = "spectrogram of Fy (64-sample Hann frames, hop 8; frame mean removed; FFTW)";
  sy.zmin = -60;
  sy.zmax = 10;
  report::HeatPanel sx = report::Spectrogram(fx, rate, 64, 8);
  sx.title = "spectrogram of Fx";
  sx.zmin = -60;
  sx.zmax = 10;
  for (const auto& [i, name] : c.onsets) {
    sy.vlines.push_back({i / rate, name, "#fff"});
    sx.vlines.push_back({i / rate, name, "#fff"});
  }
  report::Figure f;
  f.title = "Simulated cell: e1 → e5 → e8 → e10 with 1.2 s holds (cf. the paper's Figs. 5 and 11)";
  f.panel_height = 250;
  f.panels = {forces, sy, sx};
  return report::WriteSvg(dir / "sim_spectrogram.svg", f);
}

absl::Status CalibrationPicture(const TaskModel& task, const std::filesystem::path& dir,
                                std::uint64_t seed) {
  SlidingOptions so;
  so.seed = seed;
  PMON_ASSIGN_OR_RETURN(SignalRecord rec, RecordSliding(task, so));
  DetectorConfig dc;
  PMON_ASSIGN_OR_RETURN(DetectorCalibration cal, CalibrateDetector(rec.samples, dc));
  EventDetector det(dc);
  report::Series h2{"H² = Hx² + Hy² while sliding", {}, {}, report::PaletteColor(4), 1.0};
  for (std::size_t i = 0; i < rec.samples.size(); ++i) {
    det.Push(rec.samples[i]);
    if (static_cast<int>(i) >= det.lag_samples()) {
      h2.x.push_back(i / rec.sample_rate_hz);
      h2.y.push_back(det.last_h2());
    }
  }
  report::LinePanel forces;
  forces.title =
      "steady sliding along the top (20 mm/s, pressed at 12 mm/s): friction, drive ripple, noise";
  forces.xlabel = "time (s)";
  forces.ylabel = "force (N)";
  forces.series.push_back(
      Column("Fx", rec.samples, kFx, rec.sample_rate_hz, report::PaletteColor(0)));
  forces.series.push_back(
      Column("Fy", rec.samples, kFy, rec.sample_rate_hz, report::PaletteColor(1)));
  report::LinePanel hp;
  hp.title = Fmt("detector (ΔT = 1/3 s): ΔF² = mean + 3σ = %.1f (ΔF = %.2f N/s), max %.1f",
                 cal.delta_f2, cal.delta_f, cal.max_h2);
  hp.xlabel = "time (s)";
  hp.ylabel = "H² ((N/s)²)";
  hp.series.push_back(h2);
  hp.hlines.push_back({cal.delta_f2, "ΔF² (mean + 3σ)", "#c00"});
  hp.hlines.push_back({cal.mean_h2, "mean", "#888"});
  // The same detector on an event (e8: the tip passes over K1) for contrast.
  const int k = task.EventIndex("e8");
  report::LinePanel ev;
  if (k >= 0) {
    GeneratorOptions o;
    o.seed = seed;
    PMON_ASSIGN_OR_RETURN(auto cell, Cell::Create(task, DrawScenario(o, k, 0, 0), o.cell));
    for (int attempt = 0; attempt < o.max_attempts; ++attempt) {
      std::string reason;
      double sim_s = 0;
      auto ex = RunExample(*cell, k, DrawScenario(o, k, 0, attempt), o, &reason, &sim_s);
      if (!ex.ok()) continue;
      EventDetector d2(dc);
      report::Series s{"H² around e8", {}, {}, report::PaletteColor(3), 1.2};
      const auto samples = ToSamples(ex->samples());
      for (std::size_t i = 0; i < samples.size(); ++i) {
        d2.Push(samples[i]);
        if (static_cast<int>(i) >= d2.lag_samples()) {
          s.x.push_back(i / rec.sample_rate_hz);
          s.y.push_back(d2.last_h2());
        }
      }
      ev.title = "the calibrated detector on an event (e8, onset at the dotted line)";
      ev.xlabel = "time (s)";
      ev.ylabel = "H² ((N/s)²)";
      ev.series.push_back(s);
      ev.hlines.push_back({cal.delta_f2, "ΔF²", "#c00"});
      ev.vlines.push_back({ex->onset_index() / rec.sample_rate_hz, "e8", "#000"});
      break;
    }
  }
  report::Figure f;
  f.title = "Event detector calibration from a simulated sliding record (paper §4.4)";
  f.panels = {forces, hp};
  if (!ev.series.empty()) f.panels.push_back(ev);
  return report::WriteSvg(dir / "sim_calibration.svg", f);
}

}  // namespace

absl::Status WritePictures(const TaskModel& task, const std::filesystem::path& dir,
                           std::uint64_t seed) {
  for (const char* e : {"e2", "e5", "e8", "e14", "e19", "e22"}) {
    PMON_RETURN_IF_ERROR(EventTraces(task, dir, seed, e));
  }
  PMON_RETURN_IF_ERROR(SequencePicture(task, dir, seed));
  return CalibrationPicture(task, dir, seed);
}

}  // namespace pmon::sim
