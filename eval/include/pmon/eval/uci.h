#pragma once
// The UCI "Robot Execution Failures" set (Seabra Lopes & Camarinha-Matos, UCI Machine Learning
// Repository 1999, CC BY 4.0, DOI 10.24432/C5M89N) as pmon datasets.
//
// File format (lp1.data … lp5.data): see pmon/framework/uci.h, whose ParseUciFile is the reader
// (eval re-exports it and its record type here). The values are the sensor's raw counts: the
// data gives no units and pmon keeps them as given (a Sample's wrench holds them unscaled, so the
// SI convention of signal.h does NOT hold for these datasets). The 15 samples span 315 ms after the
// controller detected a failure: a period of 21 ms (about 47.6 Hz), onset at sample 0.
//
// De-duplication (the data README's integrity traps): windows whose 90 values are identical are
// one window. Of a group with one label the first instance is kept; a group with conflicting
// labels is dropped entirely (lp5 #45/#46). The importer reports what it removed.
//
// Thread-safety: plain functions over values.

#include <filesystem>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "pmon/framework/dataset.h"
#include "pmon/framework/task_model.h"
#include "pmon/framework/uci.h"

namespace pmon::eval {

// The file's record and reader live in the framework (pmon/framework/uci.h); these names keep
// eval's API.
using ::pmon::kUciChannels;
using ::pmon::kUciSamples;
using ::pmon::ParseUciFile;
using ::pmon::UciInstance;

inline constexpr double kUciWindowSeconds = 0.315;
inline constexpr double kUciSampleRateHz = kUciSamples / kUciWindowSeconds;  // 47.619 Hz
inline constexpr char kUciAttribution[] =
    "Robot Execution Failures, L. Seabra Lopes and L. M. Camarinha-Matos (Universidade Nova de "
    "Lisboa), UCI Machine Learning Repository, 1999. Licence CC BY 4.0, "
    "DOI 10.24432/C5M89N (https://doi.org/10.24432/C5M89N).";

struct DuplicateReport {
  std::vector<int> indices;  // 1-based file positions of one set of identical windows
  std::vector<std::string> labels;
  bool conflicting = false;  // labels differ: the whole group is dropped
};

struct UciImport {
  Dataset dataset;   // de-duplicated; example ids "lpN#k" with k the 1-based file position
  std::string file;  // "lp1" … (the file name without extension)
  int n_raw = 0;     // instances in the file
  int n = 0;         // after de-duplication
  std::vector<DuplicateReport> duplicates;
  std::vector<int> dropped;  // 1-based file positions removed, ascending
  // SHA256SUMS beside the file: "verified", "not checked (…)" when there is no list or the list
  // does not name the file, or "MISMATCH (…)". A mismatch does not stop the import.
  std::string checksum;
};

// Parses, verifies the checksum if a SHA256SUMS file sits beside `path`, de-duplicates and builds
// the dataset: header.source "uci:lpN", task "uci_lpN", event_names the class labels in order of
// first appearance, attribution kUciAttribution; each example has 15 samples (stamps 0, 21 ms, …),
// onset_index 0, event = class label, from_state "detected", to_state the label.
absl::StatusOr<UciImport> ImportUci(const std::filesystem::path& path);

// The classification task of one file, without geometry: a state "detected" and one state per
// class, each reached by the event of that name, so Admissible("detected") is every class in
// header order. initial "detected", goal the first class.
absl::StatusOr<TaskModel> ClassificationTask(const pmon::v1::DatasetHeader& header);

}  // namespace pmon::eval
