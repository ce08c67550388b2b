#pragma once
// Labelled event datasets and F/T logs.
//
// A dataset file (extension .pmds by convention; docs/dataset-format.md has the byte layout) is
//   8 bytes magic "PMONDS02", then records to the end of the file. Record 0 is a
//   pmon.v1.DatasetHeader, every later record a pmon.v1.EventExample. A record is a varint length
//   n, n bytes of the message, and 4 bytes (little-endian) of the CRC-32 of the varint and the n
//   bytes. An entry whose `record` is set carries a whole trial (pmon.v1.TrialRecord, e.g. from
//   pmon log import): it is read into Dataset::records, not into the examples.
// The checksum is CRC-32/IEEE (Crc32 in model_blob.h, zlib's): the checksum the model envelope
// already uses, in the standard library of both clients (Python's and Node's zlib.crc32), and it
// finds every burst of up to 32 flipped bits in a record; it guards against damage, not forgery.
// Files of the first framing (magic "PMONDS01": the same records without checksums) are still
// read; they carry no checksum, so a flipped bit there is found only when it breaks a message or
// an example's rules. Writers write "PMONDS02" only.
// Writers write to "<file>.tmp" and rename on Close, so a reader never sees half a file under the
// final name. Readers check every record's checksum, then every example (columns of equal length,
// a label from the header's vocabulary, an onset inside the samples) and report the example's
// index and field (INVALID_ARGUMENT). A damaged file is DATA_LOSS naming the file, the entry
// ("header", "example K", or "trial record K" once trial records have begun), the record's index
// and the byte offset of its first byte:
//   "x.pmds: example 2: checksum mismatch (stored 0x1c291ca3, computed 0x5f3b8e10) (record 3 at
//   byte 1187)"
// and so is a file cut short inside a record ("example 2: truncated (…)"). A foreign file is
// INVALID_ARGUMENT (bad magic), so is a header of another format; an unknown header version is
// FAILED_PRECONDITION.
//
//   PMON_ASSIGN_OR_RETURN(Dataset d, ReadDataset("train.pmds"));
//   PMON_RETURN_IF_ERROR(WriteDataset("copy.pmds", d));   // always PMONDS02
//
// F/T logs as CSV: a header row naming the columns, then one sample per row. Columns:
//   stamp_ns, fx, fy, fz, tx, ty, tz  (required; SI units)
//   x, y, theta, vx, vy, wz           (optional planar pose and twist)
// A missing value is written "nan".

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "pmon/framework/atomic_file.h"
#include "pmon/framework/event_detector.h"
#include "pmon/framework/features.h"
#include "pmon/framework/monitor_plugin.h"
#include "pmon/framework/sensor_batch.h"
#include "pmon/framework/signal.h"
#include "pmon/framework/task_model.h"
#include "pmon/v1/dataset.pb.h"

namespace pmon {

inline constexpr char kDatasetMagic[9] = "PMONDS02";    // written: checksummed records
inline constexpr char kDatasetMagicV1[9] = "PMONDS01";  // read only: no checksums
inline constexpr char kDatasetFormat[] = "pmon.dataset.v1";

struct Dataset {
  pmon::v1::DatasetHeader header;
  std::vector<pmon::v1::EventExample> examples;
  std::vector<pmon::v1::TrialRecord> records;  // whole trials with their label stamps
};

// Streams examples to a file; Close() renames the temporary into place.
class DatasetWriter {
 public:
  static absl::StatusOr<std::unique_ptr<DatasetWriter>> Open(const std::filesystem::path& path,
                                                             pmon::v1::DatasetHeader header);
  ~DatasetWriter() = default;  // without Close(), the temporary is removed, nothing published
  absl::Status Append(const pmon::v1::EventExample& example);
  absl::Status AppendRecord(const pmon::v1::TrialRecord& record);
  absl::Status Close();
  std::int64_t written() const { return written_; }

 private:
  explicit DatasetWriter(AtomicFileWriter file) : file_(std::move(file)) {}
  AtomicFileWriter file_;  // atomic_file.h: "<path>.tmp", renamed on Close
  std::string buffer_;     // one record, reused
  std::int64_t written_ = 0;
  bool closed_ = false;
};

absl::Status WriteDataset(const std::filesystem::path& path, const Dataset& dataset);
absl::StatusOr<Dataset> ReadDataset(const std::filesystem::path& path);
// The same from an open stream (e.g. a file a client named, opened by services/common
// DataDirs); `name` names it in errors.
absl::StatusOr<Dataset> ReadDataset(std::istream& in, const std::filesystem::path& name);

// Checks one example against a header: INVALID_ARGUMENT naming the field.
absl::Status ValidateExample(const pmon::v1::EventExample& example,
                             const pmon::v1::DatasetHeader& header);
// Checks a trial record: a valid batch, a non-empty trial name, labels in time order with indices
// inside the samples and stamps equal to the samples' stamps at those indices.
absl::Status ValidateRecord(const pmon::v1::TrialRecord& record);
// Checks a batch: every present column has stamp_ns.size() entries, stamps strictly increase,
// wrench values are finite (NaN allowed only as "missing axis" when the whole column is NaN).
// Errors name the sample index and the field.
absl::Status ValidateBatch(const pmon::v1::SensorBatch& batch);

// Conversions between the columnar wire form and samples: sensor_batch.h (included above).

// Per-event counts, in the header's vocabulary order.
std::vector<std::pair<std::string, int>> CountPerEvent(const Dataset& dataset);

// A CSV F/T log: a header naming stamp_ns,fx,fy,fz,tx,ty,tz (required) and x,y,theta,vx,vy,wz
// (optional), in any order, then one row per sample. INVALID_ARGUMENT naming the row and column
// for: a stamp that is not an int64 integer, stamps that do not increase, a wrench value that is
// not a finite number (nan, inf, 1e400 are refused), a motion value that is neither finite nor
// nan (nan: not recorded), a field with trailing text, a row of the wrong width.
absl::StatusOr<SignalRecord> ReadCsv(const std::filesystem::path& path, double sample_rate_hz);
absl::Status WriteCsv(const std::filesystem::path& path, const SignalRecord& record);

// Windows and features for training or evaluation, owning their storage. Each example's window
// starts `pretrigger` samples before its onset; its features are `stage` computed from the onset.
// Examples whose stream is too short are an INVALID_ARGUMENT naming the example.
struct WindowSet {
  WindowSet() = default;
  WindowSet(WindowSet&&) = default;
  WindowSet& operator=(WindowSet&&) = default;
  WindowSet(const WindowSet&) = delete;  // the views would point into the original
  std::vector<std::vector<Sample>> samples;
  std::vector<FeatureMatrix> features;
  std::vector<LabelledWindow> windows;  // views into the two vectors above
  std::vector<std::string> ids;
};
// `pretrigger` is raised to the stage's samples_before() when that is larger; an example with
// fewer samples before its onset than the stage reads is INVALID_ARGUMENT naming it.
absl::StatusOr<WindowSet> BuildWindows(const Dataset& dataset, const TaskModel& task,
                                       FeatureStage& stage, int pretrigger = 0);

// Where the windows of BuildWindows start. Default: at the labelled onset. With a detector: where
// that detector, run over the example from its first sample, first triggers within
// [onset − max_early_samples, onset + max_late_samples] — where an on-line monitor running the
// same detector would start the window (its trigger can precede the labelled onset when the
// commanded motion loads the contact first, or lag it for a soft contact). An example with no
// trigger there keeps its onset (counted in `*at_onset`); triggers so late that the feature stage
// would run out of samples are not taken. The window's onset_index is then the trigger's index.
// An example whose record holds the start of the commanded motion (motion_start_index > 0, e.g.
// pmon simulate --record-hold) is treated as the on-line monitor sees it: the samples before the
// motion fill the detector's history, triggers there are ignored and their hold-off ends at the
// motion's start (the DEC starts a primitive only once the detector has been quiet), where the
// detector is also told of the motion (NotifyMotionStart, as the DEC's MotionStart message on
// line: its motion_blank_samples apply).
struct WindowPlacement {
  const DetectorConfig* detector = nullptr;  // not owned; nullptr = at the labelled onset
  int max_early_samples = 250;               // 0.5 s at 500 Hz
  int max_late_samples = 150;                // 0.3 s (a soft landing: e10 triggers up to ~0.25 s late)
  // Augmentation: for each offset (samples, ≠ 0) one more window of the example starting that far
  // from the placed one (id "<id>@+25"), where the record holds it whole. For training sets: on
  // line the trigger's position relative to the event varies (e10's by ±70 ms).
  std::vector<int> extra_offsets;
};
absl::StatusOr<WindowSet> BuildWindows(const Dataset& dataset, const TaskModel& task,
                                       FeatureStage& stage, int pretrigger,
                                       const WindowPlacement& placement, int* at_onset = nullptr);

// The trigger BuildWindows would take for one example (its sample index), or -1 when there is
// none in the range (the window stays at the onset). `detector` is reset first; `samples` are
// the example's (ToSamples); `samples_needed` of the feature stage bounds late triggers.
int PlaceWindow(const pmon::v1::EventExample& example, std::span<const Sample> samples,
                EventDetector& detector, const WindowPlacement& placement, int samples_needed);

}  // namespace pmon
