#pragma once
// Recorded F/T logs as text: one sample per line, fields separated by commas, tabs or blanks,
// with or without a header line; and label files of `time,state` phase entries or `time,event`
// stamps. The readers check everything once, here at the edge, and every error names the file,
// the line (1-based) and the column (1-based field number and its name):
//   "run3.txt:118:4 (fz): 'x1.2' is not a number"
//
// Columns (a header line's names, or the list given as ColumnMap): t (also time, stamp), fx fy fz
// tx ty tz (also mx my mz), optional x y theta vx vy wz (planar pose and twist), trial (one file
// holding several trials), and "-" for a column to skip. A wrench axis not listed is NaN in every
// sample (a missing axis, signal.proto), never zero. Values are converted to SI: forces with
// `force_scale` (N per unit), torques with `torque_scale` (N·m per unit), time with the TimeUnit.
// Time in seconds or milliseconds is parsed as a decimal into integer nanoseconds without going
// through a double (a log written with 9 decimals of seconds reads back to the exact stamp).
//
// Rate: measured from the stamps (the median interval, per trial), never assumed and never
// resampled. An interval that is a whole number k ≥ 2 of periods (within the jitter tolerance)
// is a gap of k − 1 missing samples: reported, kept. Any other interval farther than
// `max_jitter` periods from one period is an error naming its line (the log is not at a constant
// rate); a stamp not after its predecessor (reordering, duplicates) is an error too.
//
// Allocation: the whole file is read into memory once; parsing allocates only the output.
// Threading: the functions are reentrant.

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "pmon/framework/signal.h"

namespace pmon::logs {

enum class TimeUnit { kSeconds, kMilliseconds, kNanoseconds };
// "s", "ms", "ns"; INVALID_ARGUMENT naming the value otherwise.
absl::StatusOr<TimeUnit> ParseTimeUnit(std::string_view name);
const char* TimeUnitName(TimeUnit unit);
// Nanoseconds per unit.
std::int64_t NanosPerUnit(TimeUnit unit);

// N per unit of "N", "kN", "lbf"; N·m per unit of "Nm", "Nmm", "kNm", "lbfin", "lbfft".
absl::StatusOr<double> ForceScale(std::string_view unit);
absl::StatusOr<double> TorqueScale(std::string_view unit);

// What each column of the log holds.
enum class Column {
  kSkip,
  kTime,
  kTrial,
  kFx,
  kFy,
  kFz,
  kTx,
  kTy,
  kTz,
  kX,
  kY,
  kTheta,
  kVx,
  kVy,
  kWz
};
// Names as in the header comment; INVALID_ARGUMENT naming an unknown name.
absl::StatusOr<Column> ParseColumnName(std::string_view name);
// "t,fx,fy,fz,tx,ty,tz" → columns; a list without t, or with a name twice, is INVALID_ARGUMENT.
absl::StatusOr<std::vector<Column>> ParseColumnList(std::string_view list);

struct TextLogOptions {
  std::vector<Column> columns;  // empty: the file's first line must be a header naming them
  TimeUnit time_unit = TimeUnit::kSeconds;
  double force_scale = 1.0;   // N per unit of the file's forces
  double torque_scale = 1.0;  // N·m per unit of the file's torques
  // An interval farther than this many periods from 1 (and from every whole k ≥ 2) is an error:
  // 0.25 accepts the timing jitter of a soft real-time logger, refuses a log of two rates.
  double max_jitter = 0.25;
};

// The stamps' regularity, measured per trial.
struct RateReport {
  double rate_hz = 0;          // 1e9 / period_ns
  std::int64_t period_ns = 0;  // median interval
  double max_jitter = 0;       // max |interval / period − round(interval / period)|
  std::int64_t gaps = 0;       // intervals of k ≥ 2 periods
  std::int64_t missing = 0;    // Σ (k − 1) over the gaps
  int max_gap_line = 0;        // line of the sample after the longest gap (0: none)
};

struct TrialSamples {
  std::string trial;  // "" when the file has no trial column
  std::vector<Sample> samples;
  std::vector<int> lines;  // the file line of each sample
  RateReport rate;
};

struct TextLog {
  std::vector<Column> columns;  // as used (from the header or the options)
  bool had_header = false;
  char delimiter = ',';              // ',' '\t' or ' ' (any run of blanks)
  std::vector<TrialSamples> trials;  // one entry unless the file has a trial column
};

// Reads `path`. INVALID_ARGUMENT naming file, line and column for: a bad number, a NaN or
// infinite value, a missing or extra field, a stamp not after its predecessor, an irregular
// interval (see above), a trial without samples; NOT_FOUND for a missing file.
absl::StatusOr<TextLog> ReadTextLog(const std::filesystem::path& path,
                                    const TextLogOptions& options);

// A label: at `stamp_ns` the state `state` begins (time,state files) or the event `event`
// happens (time,event files). `line` is its line in the file.
struct Label {
  std::int64_t stamp_ns = 0;
  std::string state, event;
  std::string trial;  // when the file has a trial column (trial,time,state)
  int line = 0;
};
// Reads a labels CSV whose header is `time,state` or `time,event` (optionally with a leading
// `trial` column), times in `unit`. Labels must be in time order within a trial.
absl::StatusOr<std::vector<Label>> ReadLabels(const std::filesystem::path& path, TimeUnit unit);

// Writes stamp_ns in `unit` exactly (seconds and milliseconds with all their decimals).
std::string FormatStamp(std::int64_t stamp_ns, TimeUnit unit);

}  // namespace pmon::logs
