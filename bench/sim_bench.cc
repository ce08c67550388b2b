// Prints two figures of the simulated cell (tasks/l_shape_planar.textproto):
//   1. speed on one core: simulated seconds per CPU second, one thread, 2 examples per event;
//   2. the paper's training set: 20 examples per event (500), `threads` worker threads (default 2),
//      wall seconds, with the dropped attempts per event.
// Usage: sim_bench [--per-event N] [--threads T] [--task FILE] [--seed S]
//        sim_bench --trace EVENT [--per-event N]   (timeline of N attempts, for tuning primitives)
//        sim_bench --pictures DIR                  (as pmon simulate --pictures)
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "pmon/sim/generator.h"
#include "pmon/sim/pictures.h"

int main(int argc, char** argv) {
  std::string task_file = std::string(PMON_SOURCE_DIR) + "/tasks/l_shape_planar.textproto";
  int per_event = 20, threads = 2;
  std::string trace;  // --trace EVENT: print one attempt's timeline (pose, wrench, raw contacts)
  int attempt = 0;
  std::string pictures;  // --pictures DIR: the same SVGs as `pmon simulate --pictures DIR`
  unsigned long long seed = 1;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--per-event"))
      per_event = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--threads"))
      threads = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--task"))
      task_file = argv[i + 1];
    else if (!std::strcmp(argv[i], "--seed"))
      seed = std::strtoull(argv[i + 1], nullptr, 10);
    else if (!std::strcmp(argv[i], "--trace"))
      trace = argv[i + 1];
    else if (!std::strcmp(argv[i], "--attempt"))
      attempt = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--pictures"))
      pictures = argv[i + 1];
  }
  auto task = pmon::TaskModel::FromTextFile(task_file);
  if (!task.ok()) {
    std::fprintf(stderr, "sim_bench: %s\n", std::string(task.status().message()).c_str());
    return 2;
  }
  if (!pictures.empty()) {
    auto st = pmon::sim::WritePictures(*task, pictures, seed);
    if (!st.ok()) std::fprintf(stderr, "sim_bench: %s\n", std::string(st.message()).c_str());
    return st.ok() ? 0 : 1;
  }
  if (!trace.empty()) {
    const int k = task->EventIndex(trace);
    if (k < 0) return 2;
    pmon::sim::GeneratorOptions o;
    o.seed = seed;
    for (int idx = 0; idx < per_event; ++idx) {
      const auto params = pmon::sim::DrawScenario(o, k, idx, attempt);
      auto cell = pmon::sim::Cell::Create(*task, params);
      if (!cell.ok()) return 1;
      const auto& p = task->event(k).primitive();
      (void)(*cell)->Reset({p.start_pose().x(), p.start_pose().y(), p.start_pose().theta()},
                           params);
      std::printf("example %d: friction %.3f speed %.3f angle %.3f: start state %d\n", idx,
                  params.friction(), params.speed_scale(), params.approach_angle_rad(),
                  (*cell)->contact_state());
      const auto dir = pmon::geometry::PressDirection(
          (*cell)->mapper(), *task, task->event_from(k),
          {p.start_pose().x(), p.start_pose().y(), p.start_pose().theta()});
      (void)(*cell)->SetCartesianVelocity({o.press * dir.x, o.press * dir.y, 0});
      const double a = params.approach_angle_rad(), sc = params.speed_scale();
      for (int i = 0; i < 500 * 3; ++i) {
        if (i == 350) {
          (void)(*cell)->SetCartesianVelocity({sc * (std::cos(a) * p.vx() - std::sin(a) * p.vy()),
                                               sc * (std::sin(a) * p.vx() + std::cos(a) * p.vy()),
                                               sc * p.wz()});
        }
        (*cell)->StepToNextSample();
        auto e = (*cell)->TakeEvent();
        if (i % 10 == 0 || e) {
          const auto w = (*cell)->workpiece_pose();
          const auto f = (*cell)->physical_wrench();
          std::string keys;
          for (const auto& c : (*cell)->raw_contacts()) keys += c + " ";
          std::printf("t=%.3f pose (%.5f %.5f %.4f) F (%.2f %.2f %.3f) raw %d [%s]%s\n",
                      (*cell)->time_s(), w.x, w.y, w.theta, f[0], f[1], f[2], (*cell)->raw_state(),
                      keys.c_str(), e ? (" EVENT -> " + task->state(e->to).name()).c_str() : "");
        }
        if (e && i > 350) break;
      }
    }
    return 0;
  }
  pmon::sim::GeneratorOptions one;
  one.examples_per_event = 2;
  one.threads = 1;
  one.seed = seed + 1000;
  pmon::sim::GenerationReport r1;
  auto d1 = pmon::sim::GenerateDataset(*task, one, &r1);
  if (!d1.ok()) {
    std::fprintf(stderr, "sim_bench: %s\n", std::string(d1.status().message()).c_str());
    return 1;
  }
  std::printf(
      "one core: simulated %.1f s (physics %.0f Hz, sensor 500 Hz) in %.2f s CPU: %.1fx "
      "real time\n",
      r1.simulated_s, one.cell.physics_hz, r1.cpu_s, r1.simulated_s / r1.cpu_s);
  pmon::sim::GeneratorOptions o;
  o.examples_per_event = per_event;
  o.threads = threads;
  o.seed = seed;
  pmon::sim::GenerationReport r;
  auto d = pmon::sim::GenerateDataset(*task, o, &r);
  if (!d.ok()) {
    std::fprintf(stderr, "sim_bench: %s\n", std::string(d.status().message()).c_str());
    return 1;
  }
  int dropped = 0;
  std::printf("%-6s %8s %8s  dropped\n", "event", "examples", "attempts");
  for (int k = 0; k < task->num_events(); ++k) {
    const auto& e = r.per_event[k];
    std::string why;
    for (const auto& [reason, n] : e.dropped) why += reason + ":" + std::to_string(n) + " ";
    dropped += e.attempts - e.examples;
    std::printf("%-6s %8d %8d  %s\n", task->event(k).name().c_str(), e.examples, e.attempts,
                why.c_str());
  }
  std::printf(
      "training set: %zu examples (%d per event) in %.2f s wall on %d threads "
      "(%.1f s simulated, %.1fx real time per core), %d dropped attempts, %d not made\n",
      d->examples.size(), per_event, r.wall_s, threads, r.simulated_s, r.simulated_s / r.cpu_s,
      dropped, r.failed_examples);
  return r.failed_examples == 0 ? 0 : 1;
}
