#include "pmon/eval/uci.h"

#include <algorithm>
#include <cmath>
#include <map>

#include "pmon/eval/sha256.h"
#include "pmon/framework/status.h"

namespace pmon::eval {

absl::StatusOr<UciImport> ImportUci(const std::filesystem::path& path) {
  PMON_ASSIGN_OR_RETURN(std::vector<UciInstance> raw, ParseUciFile(path));
  UciImport imp;
  imp.file = path.stem().string();
  imp.n_raw = static_cast<int>(raw.size());

  const auto sums = path.parent_path() / "SHA256SUMS";
  if (absl::Status s = VerifySha256Sums(path, sums); s.ok()) {
    imp.checksum = "verified against " + sums.string();
  } else if (absl::IsDataLoss(s)) {
    imp.checksum = "MISMATCH (" + std::string(s.message()) + ")";
  } else {
    imp.checksum = "not checked (" + std::string(s.message()) + ")";
  }

  // Group identical windows (all 90 values).
  std::map<std::vector<int>, std::vector<int>> groups;  // values → positions in raw
  std::vector<std::vector<int>> keys(raw.size());
  for (std::size_t k = 0; k < raw.size(); ++k) {
    keys[k].assign(&raw[k].values[0][0], &raw[k].values[0][0] + kUciSamples * kUciChannels);
    groups[keys[k]].push_back(static_cast<int>(k));
  }
  std::vector<bool> keep(raw.size(), true);
  for (std::size_t k = 0; k < raw.size(); ++k) {
    const auto& g = groups[keys[k]];
    if (g.size() < 2 || g.front() != static_cast<int>(k)) continue;  // report each group once
    DuplicateReport d;
    for (int m : g) {
      d.indices.push_back(raw[m].index);
      d.labels.push_back(raw[m].label);
      if (raw[m].label != raw[g.front()].label) d.conflicting = true;
    }
    for (std::size_t m = d.conflicting ? 0 : 1; m < g.size(); ++m) keep[g[m]] = false;
    imp.duplicates.push_back(std::move(d));
  }

  auto& h = imp.dataset.header;
  h.set_format(kDatasetFormat);
  h.set_version(1);
  h.set_sample_rate_hz(kUciSampleRateHz);
  h.set_task("uci_" + imp.file);
  h.set_source("uci:" + imp.file);
  h.set_description(
      "UCI Robot Execution Failures, " + imp.file +
      ": 15 samples (21 ms apart) of Fx Fy Fz Tx Ty Tz after a detected failure; raw sensor "
      "counts as given in the data (no units known, not SI); de-duplicated within the file");
  h.set_attribution(kUciAttribution);
  const std::int64_t period_ns = std::llround(1e9 * kUciWindowSeconds / kUciSamples);
  for (std::size_t k = 0; k < raw.size(); ++k) {
    if (!keep[k]) {
      imp.dropped.push_back(raw[k].index);
      continue;
    }
    const auto& r = raw[k];
    if (std::find(h.event_names().begin(), h.event_names().end(), r.label) ==
        h.event_names().end()) {
      h.add_event_names(r.label);
    }
    pmon::v1::EventExample e;
    e.set_event(r.label);
    e.set_from_state("detected");
    e.set_to_state(r.label);
    e.set_onset_index(0);
    e.set_id(imp.file + "#" + std::to_string(r.index));
    std::vector<Sample> samples(kUciSamples);
    for (int s = 0; s < kUciSamples; ++s) {
      samples[s].stamp_ns = s * period_ns;
      for (int c = 0; c < kUciChannels; ++c) samples[s].wrench[c] = r.values[s][c];
    }
    AppendSamples(samples, e.mutable_samples());
    e.mutable_samples()->set_frame_id("uci_wrist_sensor");
    imp.dataset.examples.push_back(std::move(e));
  }
  imp.n = static_cast<int>(imp.dataset.examples.size());
  for (std::size_t k = 0; k < imp.dataset.examples.size(); ++k) {
    if (absl::Status s = ValidateExample(imp.dataset.examples[k], h); !s.ok()) {
      return absl::InternalError("UCI import built an invalid example " + std::to_string(k) + ": " +
                                 std::string(s.message()));
    }
  }
  return imp;
}

absl::StatusOr<TaskModel> ClassificationTask(const pmon::v1::DatasetHeader& header) {
  if (header.event_names_size() == 0) {
    return InvalidField("header.event_names", "[]", "at least one class");
  }
  pmon::v1::Task t;
  t.set_name(header.task().empty() ? "classification" : header.task());
  t.set_description("classification of " + header.source() +
                    " windows: from 'detected', one event per class");
  auto* d = t.add_states();
  d->set_name("detected");
  d->set_description("a failure was detected; which class is it?");
  for (const auto& c : header.event_names()) {
    if (c == "detected") {
      return InvalidField("header.event_names", c, "a class name other than 'detected'");
    }
    t.add_states()->set_name(c);
    auto* e = t.add_events();
    e->set_name(c);
    e->set_from("detected");
    e->set_to(c);
  }
  t.set_initial_state("detected");
  t.set_goal_state(header.event_names(0));
  return TaskModel::FromProto(std::move(t));
}

}  // namespace pmon::eval
