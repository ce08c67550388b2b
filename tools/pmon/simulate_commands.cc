// pmon simulate: labelled event datasets from the MuJoCo cell (pmon::sim), sliding records for the
// detector's calibration, and the realism pictures of docs/simulation.md.
//
//   pmon simulate --task tasks/l_shape_planar.textproto --examples-per-event N --seed S --out FILE
//                 [--vary-friction LO,HI] [--vary-speed LO,HI] [--vary-stiffness LO,HI]
//                 [--noise-scale X] [--approach-angle RAD] [--events e1,e5] [--threads T]
//   pmon simulate --sliding --out FILE.csv [--duration S]     (prints the ΔF calibration)
//   pmon simulate --pictures DIR                               (SVGs: traces, spectrogram, ΔF)
// --json prints the figures of the dataset or the sliding calibration as one JSON line.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "commands.h"
#include "pmon/framework/dataset.h"
#include "pmon/framework/event_detector.h"
#include "pmon/geometry/transfer.h"
#include "pmon/paths/paths.h"
#include "pmon/sim/chain.h"
#include "pmon/sim/generator.h"
#include "pmon/sim/pictures.h"

namespace pmon::cli {
namespace {

bool ParseRange(const std::string& s, sim::Range* r, const char* flag) {
  if (s.empty()) return true;
  const auto comma = s.find(',');
  try {
    if (comma == std::string::npos) {
      r->lo = r->hi = std::stod(s);
    } else {
      r->lo = std::stod(s.substr(0, comma));
      r->hi = std::stod(s.substr(comma + 1));
    }
  } catch (...) {
    std::cerr << "pmon simulate: " << flag << " = '" << s << "': expected LO,HI\n";
    return false;
  }
  if (!(r->lo > 0 && r->hi >= r->lo)) {
    std::cerr << "pmon simulate: " << flag << " = '" << s << "': need 0 < LO <= HI\n";
    return false;
  }
  return true;
}

struct SimArgs {
  std::string task = paths::DataFile(paths::kDefaultTask).string();
  int per_event = 20;
  std::uint64_t seed = 1;
  std::string out;
  std::string vary_friction, vary_speed, vary_stiffness;
  double noise_scale = 1.0;
  double approach = 0.08;
  double angle_jitter = 0.02;
  bool record_hold = false;
  std::string events;
  int threads = 2;
  bool sliding = false;
  double duration = 5.0;
  std::string pictures;
  bool json = false;
  bool chain = false;
  int trials = 5;
  double transfer_speed = 0.01, transfer_rate = 0.3, after_trigger = 0.512;
  bool keep_rotation = false;
  std::string fault;
  double sensor_rate = 500.0;  // Hz
  double bias_drift = 0.0;     // N/s (SensorParams::bias_drift_n_per_s)
};

// pmon simulate --chain: the task's trajectory (or --events, a path) run primitive after primitive
// with transfers (sim/chain.h) and MuJoCo's labelled events as the trigger: is the plan physically
// feasible, before any monitor is involved?
int RunChainCommand(const TaskModel& task, const SimArgs& a, const std::vector<int>& events) {
  std::vector<int> plan = events;
  if (plan.empty()) plan.assign(task.trajectory().begin(), task.trajectory().end());
  sim::ChainOptions co;
  co.transfer.max_speed = a.transfer_speed;
  co.transfer.max_rate = a.transfer_rate;
  co.after_trigger_s = a.after_trigger;
  co.keep_rotation = a.keep_rotation;
  sim::GeneratorOptions go;
  go.seed = a.seed;
  go.noise_scale = a.noise_scale;
  go.approach_angle_rad = 0;
  go.angle_jitter_rad = 0;
  if (!ParseRange(a.vary_friction, &go.friction, "--vary-friction") ||
      !ParseRange(a.vary_speed, &go.speed, "--vary-speed") ||
      !ParseRange(a.vary_stiffness, &go.stiffness, "--vary-stiffness")) {
    return 2;
  }
  auto cell = sim::Cell::Create(task, sim::DrawScenario(go, 0, 0, 0));
  if (!cell.ok()) {
    return Fail("pmon simulate --chain", cell.status(), 1);
  }
  int reached = 0;
  nlohmann::ordered_json steps = nlohmann::ordered_json::array();
  if (!a.json) {
    std::printf("%-5s %-4s %-7s %-5s %-8s %-5s %7s %7s  %s\n", "trial", "step", "desired", "from",
                "provoked", "to", "xfer_s", "onset_s", "transfer changes / failure");
  }
  for (int t = 0; t < a.trials; ++t) {
    auto params = sim::DrawScenario(go, 0, t, 0);
    params.set_speed_scale(1.0);
    const sim::Pose start = geometry::PrimitiveStartPose(task, plan.front());
    auto r = sim::RunChain(**cell, plan, start, params, co);
    if (!r.ok()) {
      return Fail("pmon simulate --chain", r.status(), 1);
    }
    for (std::size_t i = 0; i < r->steps.size(); ++i) {
      const auto& s = r->steps[i];
      std::string changes;
      for (const auto& c : s.transfer_changes) changes += c + " ";
      if (!s.failure.empty()) changes += "FAIL: " + s.failure;
      auto st = [&](int k) { return k >= 0 ? task.state(k).name() : std::string("?"); };
      if (a.json) {
        steps.push_back({{"trial", t},
                         {"step", i},
                         {"desired", task.event(s.desired).name()},
                         {"from", st(s.from_state)},
                         {"provoked", s.event >= 0 ? task.event(s.event).name() : std::string()},
                         {"to", st(s.to_state)},
                         {"transfer_s", s.transfer_s},
                         {"onset_s", s.onset_s},
                         {"transfer_changes", s.transfer_changes},
                         {"failure", s.failure}});
        continue;
      }
      std::printf("%-5d %-4zu %-7s %-5s %-8s %-5s %7.2f %7.2f  %s\n", t, i,
                  task.event(s.desired).name().c_str(), st(s.from_state).c_str(),
                  s.event >= 0 ? task.event(s.event).name().c_str() : "-", st(s.to_state).c_str(),
                  s.transfer_s, s.onset_s, changes.c_str());
    }
    reached += r->reached ? 1 : 0;
  }
  if (a.json) {
    nlohmann::ordered_json j;
    j["trials"] = a.trials;
    j["reached"] = reached;
    j["goal"] = task.state(task.event_to(plan.back())).name();
    j["steps"] = steps;
    std::cout << j.dump() << "\n";
    return LogDone(reached == a.trials ? kExitOk : kExitFailed,
                   {{"trials", a.trials}, {"reached", reached}});
  }
  std::printf("%d / %d trials reached %s (oracle triggers, MuJoCo ground truth)\n", reached,
              a.trials, task.state(task.event_to(plan.back())).name().c_str());
  return LogDone(reached == a.trials ? kExitOk : kExitFailed,
                 {{"trials", a.trials}, {"reached", reached}});
}

int RunSliding(const TaskModel& task, const SimArgs& a) {
  sim::SlidingOptions so;
  so.duration_s = a.duration;
  so.seed = a.seed;
  so.noise_scale = a.noise_scale;
  auto rec = sim::RecordSliding(task, so);
  if (!rec.ok()) {
    return Fail("pmon simulate --sliding", rec.status(), 1);
  }
  if (!a.out.empty()) {
    if (auto st = WriteCsv(a.out, *rec); !st.ok()) {
      return Fail("pmon simulate --sliding", st, 2);
    }
    LogFileWritten("--out", a.out);
  }
  DetectorConfig dc;
  auto cal = CalibrateDetector(rec->samples, dc);
  if (!cal.ok()) {
    return Fail("pmon simulate --sliding", cal.status(), 1);
  }
  auto done = [&] {
    return LogDone(kExitOk, {{"samples", rec->samples.size()}, {"delta_f", cal->delta_f}});
  };
  if (a.json) {
    nlohmann::ordered_json j;
    j["samples"] = rec->samples.size();
    j["duration_s"] = rec->samples.size() / rec->sample_rate_hz;
    j["delta_t_s"] = dc.delta_t_s;
    j["mean_h2"] = cal->mean_h2;
    j["sigma_h2"] = cal->sigma_h2;
    j["delta_f2"] = cal->delta_f2;
    j["delta_f"] = cal->delta_f;
    j["max_h2"] = cal->max_h2;
    j["out"] = a.out;
    std::cout << j.dump() << "\n";
    return done();
  }
  std::printf("sliding record: %zu samples (%.1f s) along %s%s%s\n", rec->samples.size(),
              rec->samples.size() / rec->sample_rate_hz, "the top surface",
              a.out.empty() ? "" : ", written to ", a.out.c_str());
  std::printf(
      "calibration (ΔT = %.4f s, k = 3): mean H² = %.3f, σ = %.3f, ΔF² = %.3f, ΔF = %.3f "
      "N/s, max H² while sliding = %.3f\n",
      dc.delta_t_s, cal->mean_h2, cal->sigma_h2, cal->delta_f2, cal->delta_f, cal->max_h2);
  return done();
}

}  // namespace

void AddSimulateCommands(CLI::App& app) {
  CLI::App* sub = app.add_subcommand(
      "simulate", "Simulated Scorbot cell (MuJoCo): labelled event datasets, sliding records");
  auto a = std::make_shared<SimArgs>();
  sub->add_option("--task", a->task, "Task file")->capture_default_str();
  sub->add_option("--examples-per-event", a->per_event, "Examples per event")
      ->capture_default_str();
  sub->add_option("--seed", a->seed, "Seed")->check(SeedValidator())->capture_default_str();
  sub->add_option("--out", a->out, "Dataset (.pmds) to write; with --sliding a CSV");
  sub->add_option("--vary-friction", a->vary_friction, "Friction range LO,HI (default 0.25,0.35)");
  sub->add_option("--vary-speed", a->vary_speed, "Speed scale range LO,HI (default 0.85,1.15)");
  sub->add_option("--vary-stiffness", a->vary_stiffness,
                  "Contact stiffness scale range LO,HI (default 0.7,1.4)");
  sub->add_option("--noise-scale", a->noise_scale, "Sensor noise multiplier")
      ->capture_default_str();
  sub->add_option("--approach-angle", a->approach, "Nominal approach angles ±RAD")
      ->capture_default_str();
  sub->add_option("--angle-jitter", a->angle_jitter,
                  "Uniform ±RAD on top of the nominal approach angle")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  sub->add_flag("--record-hold,!--no-record-hold", a->record_hold,
                "Record each example from its reset (the hold, then the primitive) instead of "
                "0.6 s before the onset (--no-record-hold, the default); marks the primitive's "
                "start (motion_start_index), so that window placement by a detector sees what "
                "an on-line detector sees");
  sub->add_option("--events", a->events, "Only these events, e.g. e1,e5 (default all)");
  sub->add_option("--threads", a->threads, "Worker threads")->capture_default_str();
  sub->add_flag("--sliding", a->sliding,
                "Record sliding along a surface; print the ΔF calibration");
  sub->add_option("--duration", a->duration, "Sliding record length, s")->capture_default_str();
  sub->add_option("--pictures", a->pictures, "Write the realism pictures (SVG) into this folder");
  sub->add_flag("--json", a->json,
                "Print the figures as one JSON line: {\"examples\",\"dropped_attempts\","
                "\"failed_examples\",\"simulated_s\",\"wall_s\",\"cpu_s\",\"out\","
                "\"per_event\":{\"e1\":{\"from\",\"to\",\"examples\",\"attempts\","
                "\"dropped\"}}} (--sliding: the ΔF calibration; --chain: \"trials\",\"reached\","
                "\"goal\",\"steps\")");
  sub->add_flag("--chain", a->chain,
                "Run the task's trajectory (or --events, a path) primitive after primitive with "
                "transfers to each start pose, MuJoCo's labels as the trigger; prints each step");
  sub->add_option("--trials", a->trials, "--chain: trials (scenarios from --seed)")
      ->capture_default_str();
  sub->add_option("--transfer-speed", a->transfer_speed, "--chain: transfer speed limit, m/s")
      ->capture_default_str();
  sub->add_option("--transfer-rate", a->transfer_rate, "--chain: transfer rate limit, rad/s")
      ->capture_default_str();
  sub->add_option("--after-event", a->after_trigger,
                  "--chain: seconds the primitive's translation continues after the event "
                  "(pmon demo / pmon-dec --after-trigger is the DEC's motion mode instead)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  sub->add_flag("--keep-rotation", a->keep_rotation,
                "--chain: keep the whole primitive (with its rotation) after the event");
  sub->add_option("--fault", a->fault,
                  "A physical fault in every example, labelled (jam, misgrasp, slip, collision; "
                  "sim/include/pmon/sim/physical_fault.h)");
  sub->add_option("--sensor-rate", a->sensor_rate,
                  "F/T sample rate, Hz (the physics runs at 2000 Hz: a divisor of it)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  sub->add_option("--bias-drift", a->bias_drift,
                  "Thermal bias drift: sigma of a per-reset drift rate, N/s (moments scaled; the "
                  "sensor tared up to 60 s before; sim/include/pmon/sim/cell.h)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  OnRun(sub, [a]() {
    auto task = TaskModel::FromTextFile(a->task);
    if (!task.ok()) {
      return Fail("pmon simulate", task.status(), 2);
    }
    if (auto st = CheckOutputFile("--out", a->out); !st.ok()) return Fail("pmon simulate", st, 2);
    LogStart({{"mode", a->sliding            ? "sliding"
                       : a->chain            ? "chain"
                       : a->pictures.empty() ? "dataset"
                                             : "pictures"},
              {"task", a->task},
              {"seed", a->seed},
              {"examples_per_event", a->per_event},
              {"events", a->events.empty() ? std::string("all") : a->events},
              {"fault", a->fault.empty() ? std::string("none") : a->fault},
              {"out", a->out}});
    if (a->sliding) return RunSliding(*task, *a);
    sim::GeneratorOptions o;
    o.examples_per_event = a->per_event;
    o.seed = a->seed;
    o.noise_scale = a->noise_scale;
    o.approach_angle_rad = a->approach;
    o.angle_jitter_rad = a->angle_jitter;
    o.record_hold = a->record_hold;
    o.threads = a->threads;
    o.cell.sensor_hz = a->sensor_rate;
    o.cell.sensor.bias_drift_n_per_s = a->bias_drift;
    // Keep the 256 samples after the onset the feature stages need at a lower rate.
    o.post_s = std::max(o.post_s, (256 + 16) / a->sensor_rate);
    if (auto f = sim::ParsePhysicalFault(a->fault); f.ok()) {
      o.fault = *f;
    } else {
      std::cerr << "pmon simulate: --" << f.status().message() << "\n";
      return 2;
    }
    if (!ParseRange(a->vary_friction, &o.friction, "--vary-friction") ||
        !ParseRange(a->vary_speed, &o.speed, "--vary-speed") ||
        !ParseRange(a->vary_stiffness, &o.stiffness, "--vary-stiffness")) {
      return 2;
    }
    if (!a->events.empty()) {
      std::stringstream ss(a->events);
      std::string name;
      while (std::getline(ss, name, ',')) {
        const int k = task->EventIndex(name);
        if (k < 0) {
          std::cerr << "pmon simulate: --events: no event '" << name << "' in the task\n";
          return 2;
        }
        o.events.push_back(k);
      }
    }
    if (a->chain) return RunChainCommand(*task, *a, o.events);
    if (!a->pictures.empty()) {
      if (auto st = CheckOutputFolder("--pictures", a->pictures); !st.ok()) {
        return Fail("pmon simulate", st, 2);
      }
      if (auto st = sim::WritePictures(*task, a->pictures, o.seed); !st.ok()) {
        return Fail("pmon simulate --pictures", st, kExitFailed);
      }
      LogFileWritten("--pictures", a->pictures);
      return LogDone(kExitOk);
    }
    Progress progress("pmon simulate", Quiet());
    o.progress = [&progress](int done, int total) { progress.Count(done, total, "examples"); };
    sim::GenerationReport rep;
    auto ds = sim::GenerateDataset(*task, o, &rep);
    if (!ds.ok()) {
      return Fail("pmon simulate", ds.status(), 1);
    }
    if (!a->out.empty()) {
      if (auto st = WriteDataset(a->out, *ds); !st.ok()) {
        return Fail("pmon simulate", st, 2);
      }
      LogFileWritten("--out", a->out);
    }
    auto done = [&] {
      return LogDone(rep.failed_examples == 0 ? kExitOk : kExitFailed,
                     {{"examples", ds->examples.size()},
                      {"failed_examples", rep.failed_examples},
                      {"simulated_s", rep.simulated_s},
                      {"wall_s", rep.wall_s},
                      {"cpu_s", rep.cpu_s}});
    };
    if (a->json) {
      nlohmann::ordered_json j;
      int dropped = 0;
      nlohmann::ordered_json per = nlohmann::ordered_json::object();
      for (int k = 0; k < task->num_events(); ++k) {
        const auto& r = rep.per_event[k];
        if (r.attempts == 0) continue;
        dropped += r.attempts - r.examples;
        nlohmann::ordered_json why = nlohmann::ordered_json::object();
        for (const auto& [reason, n] : r.dropped) why[reason] = n;
        per[task->event(k).name()] = {{"from", task->state(task->event_from(k)).name()},
                                      {"to", task->state(task->event_to(k)).name()},
                                      {"examples", r.examples},
                                      {"attempts", r.attempts},
                                      {"dropped", why}};
      }
      j["examples"] = ds->examples.size();
      j["dropped_attempts"] = dropped;
      j["failed_examples"] = rep.failed_examples;
      j["simulated_s"] = rep.simulated_s;
      j["wall_s"] = rep.wall_s;
      j["cpu_s"] = rep.cpu_s;
      j["out"] = a->out;
      j["per_event"] = per;
      std::cout << j.dump() << "\n";
      return done();
    }
    std::printf("%-6s %-5s %-5s %8s %8s  %s\n", "event", "from", "to", "examples", "attempts",
                "dropped (reason: count)");
    int retries = 0;
    for (int k = 0; k < task->num_events(); ++k) {
      const auto& r = rep.per_event[k];
      if (r.attempts == 0) continue;
      std::string drops;
      for (const auto& [why, n] : r.dropped) drops += why + ":" + std::to_string(n) + " ";
      retries += r.attempts - r.examples;
      std::printf("%-6s %-5s %-5s %8d %8d  %s\n", task->event(k).name().c_str(),
                  task->state(task->event_from(k)).name().c_str(),
                  task->state(task->event_to(k)).name().c_str(), r.examples, r.attempts,
                  drops.c_str());
    }
    std::printf(
        "%zu examples, %d dropped attempts, %d examples not made; simulated %.1f s in %.2f "
        "s wall (%.1f× real time overall, %.1f× per core-second)%s%s\n",
        ds->examples.size(), retries, rep.failed_examples, rep.simulated_s, rep.wall_s,
        rep.simulated_s / rep.wall_s, rep.simulated_s / std::max(rep.cpu_s, 1e-9),
        a->out.empty() ? "" : "; wrote ", a->out.c_str());
    return done();
  });
}

PMON_REGISTER_COMMANDS(AddSimulateCommands, 40)

}  // namespace pmon::cli
