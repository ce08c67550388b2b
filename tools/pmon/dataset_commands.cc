// pmon dataset info FILE [--json]; pmon dataset export-csv FILE --example ID --out CSV [--json];
// pmon dataset triggers FILE [--detector JSON] [--features JSON] [--json]
#include <algorithm>
#include <cmath>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>

#include "commands.h"
#include "pmon/eval/metrics.h"
#include "pmon/framework/dataset.h"
#include "pmon/framework/pipeline.h"

namespace pmon::cli {

void AddTriggersCommand(CLI::App* ds);

void AddDatasetCommands(CLI::App& app) {
  CLI::App* ds = app.add_subcommand("dataset", "Labelled event datasets (.pmds)");
  ds->require_subcommand(1);

  CLI::App* info = ds->add_subcommand("info", "Summarise a dataset: examples, rate, per-event counts");
  auto file = std::make_shared<std::string>();
  auto json = std::make_shared<bool>(false);
  info->add_option("FILE", *file, "Dataset file")->required();
  info->add_flag("--json", *json,
                 "Print {\"examples\":n,\"sample_rate_hz\":r,\"per_event\":{\"e1\":k,…},…}");
  OnRun(info, [file, json]() {
    auto d = ReadDataset(*file);
    if (!d.ok()) {
      std::cerr << "pmon dataset info: " << d.status().message() << "\n";
      return 2;
    }
    const auto counts = CountPerEvent(*d);
    std::int64_t samples = 0;
    for (const auto& e : d->examples) samples += e.samples().stamp_ns_size();
    const double mean_len = d->examples.empty() ? 0.0 : double(samples) / d->examples.size();
    if (*json) {
      nlohmann::json j;
      j["examples"] = d->examples.size();
      j["sample_rate_hz"] = d->header.sample_rate_hz();
      j["task"] = d->header.task();
      j["source"] = d->header.source();
      j["mean_samples_per_example"] = mean_len;
      j["per_event"] = nlohmann::json::object();
      for (const auto& [name, c] : counts) j["per_event"][name] = c;
      std::cout << j.dump() << "\n";
      return 0;
    }
    std::cout << *file << ": " << d->examples.size() << " examples, "
              << d->header.sample_rate_hz() << " Hz, task '" << d->header.task() << "', source '"
              << d->header.source() << "', " << std::lround(mean_len) << " samples per example\n";
    if (!d->header.attribution().empty()) std::cout << "attribution: " << d->header.attribution() << "\n";
    std::printf("\n%-24s %8s\n", "event", "examples");
    for (const auto& [name, c] : counts) std::printf("%-24s %8d\n", name.c_str(), c);
    return 0;
  });

  CLI::App* exp = ds->add_subcommand("export-csv", "Write one example's F/T stream as CSV");
  auto efile = std::make_shared<std::string>();
  auto id = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  exp->add_option("FILE", *efile, "Dataset file")->required();
  exp->add_option("--example", *id, "Example id (see the dataset), or its 0-based index")->required();
  exp->add_option("--out", *out, "CSV file to write")->required();
  auto ejson = std::make_shared<bool>(false);
  exp->add_flag("--json", *ejson,
                "Print {\"out\":path,\"example\":id,\"event\":e,\"samples\":n,\"onset_index\":i,"
                "\"frame_id\":f} instead of the sentence");
  OnRun(exp, [efile, id, out, ejson]() {
    if (auto st = CheckOutputFile("--out", *out); !st.ok()) {
      return Fail("pmon dataset export-csv", st, 2);
    }
    auto d = ReadDataset(*efile);
    if (!d.ok()) {
      std::cerr << "pmon dataset export-csv: " << d.status().message() << "\n";
      return 2;
    }
    const pmon::v1::EventExample* ex = nullptr;
    for (const auto& e : d->examples) {
      if (e.id() == *id) ex = &e;
    }
    if (!ex && !id->empty() && std::all_of(id->begin(), id->end(), ::isdigit)) {
      const std::size_t i = std::stoul(*id);
      if (i < d->examples.size()) ex = &d->examples[i];
    }
    if (!ex) {
      std::cerr << "pmon dataset export-csv: no example '" << *id << "'\n";
      return 2;
    }
    SignalRecord rec;
    rec.sample_rate_hz = d->header.sample_rate_hz();
    rec.frame_id = ex->samples().frame_id();
    rec.samples = ToSamples(ex->samples());
    if (auto s = WriteCsv(*out, rec); !s.ok()) {
      std::cerr << "pmon dataset export-csv: " << s.message() << "\n";
      return 1;
    }
    if (*ejson) {
      nlohmann::json j;
      j["out"] = *out;
      j["example"] = ex->id();
      j["event"] = ex->event();
      j["samples"] = rec.samples.size();
      j["onset_index"] = ex->onset_index();
      j["frame_id"] = rec.frame_id;
      std::cout << j.dump() << "\n";
      return 0;
    }
    std::cout << "wrote " << rec.samples.size() << " samples of " << ex->event() << " (onset at "
              << ex->onset_index() << ") to " << *out << "\n";
    return 0;
  });
  AddTriggersCommand(ds);
}

namespace {

// pmon dataset triggers: where a detector triggers in each example, relative to the labelled
// onset — the placement pmon-monitor --train-windows trigger uses (PlaceWindow).
int RunTriggers(const std::string& file, const std::string& detector_json,
                const std::string& features_json, bool json) {
  auto d = ReadDataset(file);
  if (!d.ok()) {
    std::cerr << "pmon dataset triggers: " << d.status().message() << "\n";
    return 2;
  }
  DetectorConfig defaults;
  defaults.sample_rate_hz = d->header.sample_rate_hz();
  auto dc = ParseDetectorConfig(detector_json, defaults);
  if (!dc.ok()) {
    std::cerr << "pmon dataset triggers: --detector: " << dc.status().message() << "\n";
    return 2;
  }
  if (auto st = ValidateDetectorConfig(*dc); !st.ok()) {
    std::cerr << "pmon dataset triggers: --detector: " << st.message() << "\n";
    return 2;
  }
  auto stage = MakeFeatureStage(features_json, d->header.sample_rate_hz());
  if (!stage.ok()) {
    std::cerr << "pmon dataset triggers: --features: " << stage.status().message() << "\n";
    return 2;
  }
  EventDetector det(*dc);
  const WindowPlacement placement{&*dc};
  const double ms = 1e3 / d->header.sample_rate_hz();
  struct PerEvent {
    int examples = 0, with_motion = 0;
    std::vector<double> offset_ms, after_motion_ms;
  };
  std::map<std::string, PerEvent> per;
  for (const auto& e : d->examples) {
    auto& pe = per[e.event()];
    ++pe.examples;
    pe.with_motion += e.motion_start_index() > 0;
    const std::vector<Sample> s = ToSamples(e.samples());
    const int k = PlaceWindow(e, s, det, placement, (*stage)->samples_needed());
    if (k < 0) continue;
    pe.offset_ms.push_back((k - e.onset_index()) * ms);
    if (e.motion_start_index() > 0) pe.after_motion_ms.push_back((k - e.motion_start_index()) * ms);
  }
  if (json) {
    nlohmann::json j;
    j["detector"] = nlohmann::json::parse(detector_json.empty() ? "{}" : detector_json);
    for (const auto& [name, pe] : per) {
      auto& o = j["per_event"][name];
      o["examples"] = pe.examples;
      o["triggered"] = pe.offset_ms.size();
      o["with_motion_start"] = pe.with_motion;
      o["offset_ms_p10"] = eval::Percentile(pe.offset_ms, 0.1);
      o["offset_ms_p50"] = eval::Percentile(pe.offset_ms, 0.5);
      o["offset_ms_p90"] = eval::Percentile(pe.offset_ms, 0.9);
      o["after_motion_ms_p50"] = eval::Percentile(pe.after_motion_ms, 0.5);
    }
    std::cout << j.dump() << "\n";
    return 0;
  }
  std::printf("%s: trigger − labelled onset (ms), detector %s; window range [−%d, +%d] samples\n",
              file.c_str(), detector_json.empty() ? "{}" : detector_json.c_str(),
              placement.max_early_samples, placement.max_late_samples);
  std::printf("%-8s %8s %9s %8s %8s %8s %14s\n", "event", "examples", "triggered", "p10", "p50",
              "p90", "after motion");
  for (const auto& [name, pe] : per) {
    std::printf("%-8s %8d %9zu %8.0f %8.0f %8.0f %14.0f\n", name.c_str(), pe.examples,
                pe.offset_ms.size(), eval::Percentile(pe.offset_ms, 0.1), eval::Percentile(pe.offset_ms, 0.5),
                eval::Percentile(pe.offset_ms, 0.9), eval::Percentile(pe.after_motion_ms, 0.5));
  }
  return 0;
}

}  // namespace

void AddTriggersCommand(CLI::App* ds) {
  CLI::App* tr = ds->add_subcommand(
      "triggers",
      "Where a detector triggers in each example relative to its labelled onset, per event (the "
      "window placement of pmon-monitor --train-windows trigger)");
  auto file = std::make_shared<std::string>();
  auto detector = std::make_shared<std::string>("{}");
  auto features = std::make_shared<std::string>(R"({"type":"spectral"})");
  auto json = std::make_shared<bool>(false);
  tr->add_option("FILE", *file, "Dataset file")->required();
  tr->add_option("--detector", *detector, "Detector JSON (pmon-monitor --detector)")
      ->capture_default_str();
  tr->add_option("--features", *features,
                 "Feature stage JSON (its window length bounds late triggers)")
      ->capture_default_str();
  tr->add_flag("--json", *json,
               "Print {\"per_event\":{\"e1\":{\"examples\":n,\"triggered\":k,"
               "\"offset_ms_p10\":…,\"offset_ms_p50\":…,\"offset_ms_p90\":…,…}}}");
  OnRun(tr, [file, detector, features, json]() {
    return RunTriggers(*file, *detector, *features, *json);
  });
}

PMON_REGISTER_COMMANDS(AddDatasetCommands, 20)

}  // namespace pmon::cli
