#include "pmon/framework/dataset.h"

#include <google/protobuf/io/coded_stream.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <optional>
#include <sstream>

#include "pmon/framework/model_blob.h"
#include "pmon/framework/status.h"

namespace pmon {
namespace fs = std::filesystem;

namespace {

// Appends one record: varint length, the message, CRC-32 of both (4 bytes, little-endian).
bool WriteRecord(const google::protobuf::MessageLite& message, std::string& buffer,
                 std::ostream& out) {
  const std::size_t n = message.ByteSizeLong();
  std::uint8_t prefix[10];
  const std::uint8_t* end =
      google::protobuf::io::CodedOutputStream::WriteVarint64ToArray(n, prefix);
  buffer.assign(reinterpret_cast<const char*>(prefix), end - prefix);
  if (!message.AppendToString(&buffer)) return false;  // e.g. a message beyond 2 GiB
  const std::uint32_t crc = Crc32(buffer);
  const char le[4] = {static_cast<char>(crc), static_cast<char>(crc >> 8),
                      static_cast<char>(crc >> 16), static_cast<char>(crc >> 24)};
  out.write(buffer.data(), static_cast<std::streamsize>(buffer.size()));
  out.write(le, 4);
  return static_cast<bool>(out);
}

// Reads the records after the magic, keeping the byte offset for the errors. Memory: one record
// (a length prefix claiming more than the file holds costs no more than the file's bytes).
class RecordReader {
 public:
  RecordReader(std::istream& in, const fs::path& name, bool checksummed)
      : in_(in), name_(name.string()), checksummed_(checksummed) {}

  // The next record's message bytes (valid until the next call); std::nullopt when the file ends
  // exactly before a record and `may_end`. `what` names the entry in errors ("example 2").
  absl::StatusOr<std::optional<std::string_view>> Next(const std::string& what, bool may_end) {
    const std::int64_t at = offset_;
    buffer_.clear();
    std::uint64_t n = 0;
    for (int shift = 0;; shift += 7) {
      const int c = in_.get();
      if (c == std::char_traits<char>::eof()) {
        if (buffer_.empty()) {
          if (may_end) return std::nullopt;
          return Loss(what, at, "truncated (the file ends before it)");
        }
        return Loss(what, at, "truncated (in its length prefix)");
      }
      buffer_.push_back(static_cast<char>(c));
      if (shift > 63) return Loss(what, at, "corrupt (a length prefix longer than 10 bytes)");
      n |= static_cast<std::uint64_t>(c & 0x7f) << shift;
      if ((c & 0x80) == 0) break;
    }
    const std::size_t prefix = buffer_.size();
    // protobuf parses no message of 2 GiB or more, so no writer wrote one.
    if (n > static_cast<std::uint64_t>(std::numeric_limits<int>::max())) {
      return Loss(what, at,
                  "corrupt (length " + std::to_string(n) + " bytes, beyond protobuf's 2 GiB)");
    }
    const std::size_t want = prefix + n + (checksummed_ ? 4 : 0);
    constexpr std::size_t kChunk = std::size_t{1} << 20;
    while (buffer_.size() < want) {
      const std::size_t old = buffer_.size();
      const std::size_t k = std::min(kChunk, want - old);
      buffer_.resize(old + k);
      in_.read(buffer_.data() + old, static_cast<std::streamsize>(k));
      if (static_cast<std::size_t>(in_.gcount()) < k) {
        const std::size_t got = old + in_.gcount() - prefix;
        return Loss(what, at,
                    got < n ? "truncated (" + std::to_string(got) + " of " + std::to_string(n) +
                                  " message bytes)"
                            : "truncated (" + std::to_string(got - n) +
                                  " of the 4 bytes of its checksum)");
      }
    }
    offset_ += static_cast<std::int64_t>(want);
    if (checksummed_) {
      const auto* p = reinterpret_cast<const unsigned char*>(buffer_.data() + prefix + n);
      const std::uint32_t stored = p[0] | p[1] << 8 | p[2] << 16 | std::uint32_t{p[3]} << 24;
      const std::uint32_t computed = Crc32(std::string_view(buffer_).substr(0, prefix + n));
      if (stored != computed) {
        return Loss(what, at, "checksum mismatch (stored " + Hex(stored) + ", computed " +
                                  Hex(computed) + ")");
      }
    }
    last_ = at;
    ++index_;
    return std::string_view(buffer_).substr(prefix, n);
  }

  // DATA_LOSS for the record just read: its bytes were whole (and their checksum right) but are
  // not the message they should be.
  absl::Status NotA(const std::string& what, std::string_view message_type) const {
    return Loss(what, last_, "corrupt (not a " + std::string(message_type) + ")", index_ - 1);
  }

 private:
  static std::string Hex(std::uint32_t v) {
    char s[11];
    std::snprintf(s, sizeof(s), "0x%08x", v);
    return s;
  }
  absl::Status Loss(const std::string& what, std::int64_t at, const std::string& problem,
                    int index = -1) const {
    return absl::DataLossError(name_ + ": " + what + ": " + problem + " (record " +
                               std::to_string(index < 0 ? index_ : index) + " at byte " +
                               std::to_string(at) + ")");
  }

  std::istream& in_;
  std::string name_;
  bool checksummed_;
  std::string buffer_;
  std::int64_t offset_ = 8;  // of the next record: after the magic
  std::int64_t last_ = 8;    // of the record Next returned last
  int index_ = 0;            // of the next record (the header is record 0)
};

}  // namespace

absl::StatusOr<std::unique_ptr<DatasetWriter>> DatasetWriter::Open(const fs::path& path,
                                                                   pmon::v1::DatasetHeader header) {
  if (header.format().empty()) header.set_format(kDatasetFormat);
  if (header.version() == 0) header.set_version(1);
  if (!(header.sample_rate_hz() > 0)) {
    return InvalidField("header.sample_rate_hz", header.sample_rate_hz(), "sample_rate_hz > 0");
  }
  PMON_ASSIGN_OR_RETURN(AtomicFileWriter file, AtomicFileWriter::Open(path));
  std::unique_ptr<DatasetWriter> w(new DatasetWriter(std::move(file)));
  std::ostream& out = w->file_.stream();
  out.write(kDatasetMagic, 8);
  if (!WriteRecord(header, w->buffer_, out)) {
    return absl::UnavailableError("cannot write dataset header to " +
                                  w->file_.temporary().string());
  }
  return w;
}

absl::Status DatasetWriter::Append(const pmon::v1::EventExample& example) {
  if (closed_) return absl::FailedPreconditionError("dataset writer already closed");
  if (!WriteRecord(example, buffer_, file_.stream())) {
    return absl::UnavailableError("write failed for " + file_.temporary().string());
  }
  ++written_;
  return absl::OkStatus();
}

absl::Status DatasetWriter::AppendRecord(const pmon::v1::TrialRecord& record) {
  pmon::v1::EventExample entry;
  *entry.mutable_record() = record;
  return Append(entry);
}

absl::Status DatasetWriter::Close() {
  if (closed_) return absl::OkStatus();
  PMON_RETURN_IF_ERROR(file_.Commit());
  closed_ = true;
  return absl::OkStatus();
}

absl::Status WriteDataset(const fs::path& path, const Dataset& dataset) {
  PMON_ASSIGN_OR_RETURN(auto w, DatasetWriter::Open(path, dataset.header));
  for (const auto& e : dataset.examples) PMON_RETURN_IF_ERROR(w->Append(e));
  for (const auto& r : dataset.records) PMON_RETURN_IF_ERROR(w->AppendRecord(r));
  return w->Close();
}

absl::StatusOr<Dataset> ReadDataset(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError("cannot open dataset " + path.string());
  return ReadDataset(in, path);
}

absl::StatusOr<Dataset> ReadDataset(std::istream& in, const fs::path& path) {
  char magic[8] = {};
  in.read(magic, 8);
  const bool v2 = in.gcount() == 8 && std::memcmp(magic, kDatasetMagic, 8) == 0;
  const bool v1 = in.gcount() == 8 && std::memcmp(magic, kDatasetMagicV1, 8) == 0;
  if (!v1 && !v2) {
    return absl::InvalidArgumentError(path.string() + " is not a pmon dataset (bad magic)");
  }
  RecordReader records(in, path, /*checksummed=*/v2);
  Dataset d;
  PMON_ASSIGN_OR_RETURN(std::optional<std::string_view> bytes, records.Next("header", /*may_end=*/false));
  if (!d.header.ParseFromArray(bytes->data(), static_cast<int>(bytes->size()))) {
    return records.NotA("header", "pmon.v1.DatasetHeader");
  }
  if (d.header.format() != kDatasetFormat) {
    return absl::InvalidArgumentError(path.string() + ": header.format = '" + d.header.format() +
                                      "', expected '" + kDatasetFormat + "'");
  }
  if (d.header.version() != 1) {
    return absl::FailedPreconditionError(path.string() + ": dataset version " +
                                         std::to_string(d.header.version()) + " not supported");
  }
  for (;;) {
    // Writers put the examples first; an entry after a trial record is named as a trial record.
    const std::string what = d.records.empty()
                                 ? "example " + std::to_string(d.examples.size())
                                 : "trial record " + std::to_string(d.records.size());
    PMON_ASSIGN_OR_RETURN(bytes, records.Next(what, /*may_end=*/true));
    if (!bytes) break;
    pmon::v1::EventExample e;
    if (!e.ParseFromArray(bytes->data(), static_cast<int>(bytes->size()))) {
      return records.NotA(what, "pmon.v1.EventExample");
    }
    if (e.has_record()) {
      if (absl::Status s = ValidateRecord(e.record()); !s.ok()) {
        return absl::Status(s.code(), path.string() + ": record " +
                                          std::to_string(d.records.size()) + ": " +
                                          std::string(s.message()));
      }
      d.records.push_back(std::move(*e.mutable_record()));
      continue;
    }
    if (absl::Status s = ValidateExample(e, d.header); !s.ok()) {
      return absl::Status(s.code(), path.string() + ": example " +
                                        std::to_string(d.examples.size()) + ": " +
                                        std::string(s.message()));
    }
    d.examples.push_back(std::move(e));
  }
  return d;
}

absl::Status ValidateBatch(const pmon::v1::SensorBatch& b) {
  const int n = b.stamp_ns_size();
  struct Col {
    const char* name;
    const google::protobuf::RepeatedField<double>* values;
    bool required;
  };
  const Col cols[] = {{"fx", &b.fx(), true},  {"fy", &b.fy(), true},  {"fz", &b.fz(), true},
                      {"tx", &b.tx(), true},  {"ty", &b.ty(), true},  {"tz", &b.tz(), true},
                      {"x", &b.x(), false},   {"y", &b.y(), false},   {"theta", &b.theta(), false},
                      {"vx", &b.vx(), false}, {"vy", &b.vy(), false}, {"wz", &b.wz(), false}};
  for (const Col& c : cols) {
    const int m = c.values->size();
    if (m == 0 && !c.required) continue;
    if (m != n) {
      return absl::InvalidArgumentError(std::string("batch.") + c.name + " has " +
                                        std::to_string(m) + " values for " + std::to_string(n) +
                                        " stamps");
    }
  }
  for (int i = 1; i < n; ++i) {
    if (b.stamp_ns(i) <= b.stamp_ns(i - 1)) {
      return absl::InvalidArgumentError(
          "sample " + std::to_string(i) + ": stamp_ns = " + std::to_string(b.stamp_ns(i)) +
          ". Violated constraint: stamps strictly increase (previous " +
          std::to_string(b.stamp_ns(i - 1)) + ")");
    }
  }
  for (const Col& c : cols) {
    if (c.values->empty()) continue;
    // A column that is NaN throughout is a missing axis; a NaN or inf among numbers is bad data.
    bool all_nan = true;
    for (double v : *c.values) all_nan = all_nan && std::isnan(v);
    if (all_nan) continue;
    for (int i = 0; i < n; ++i) {
      if (!std::isfinite(c.values->Get(i))) {
        std::ostringstream os;
        os << "sample " << i << ": " << c.name << " = " << c.values->Get(i)
           << ". Violated constraint: finite (a missing axis is NaN for the whole batch)";
        return absl::InvalidArgumentError(os.str());
      }
    }
  }
  return absl::OkStatus();
}

absl::Status ValidateRecord(const pmon::v1::TrialRecord& r) {
  if (r.trial().empty()) return InvalidField("record.trial", "\"\"", "a non-empty trial name");
  if (absl::Status s = ValidateBatch(r.samples()); !s.ok()) {
    return absl::Status(s.code(), "trial '" + r.trial() + "': " + std::string(s.message()));
  }
  const int n = r.samples().stamp_ns_size();
  for (int k = 0; k < r.labels_size(); ++k) {
    const auto& l = r.labels(k);
    const std::string where = "trial '" + r.trial() + "' labels[" + std::to_string(k) + "]";
    if (l.index() < 0 || l.index() >= n) {
      return InvalidField(where + ".index", l.index(),
                          "0 <= index < samples (" + std::to_string(n) + ")");
    }
    if (l.stamp_ns() != r.samples().stamp_ns(l.index())) {
      return InvalidField(where + ".stamp_ns", l.stamp_ns(),
                          "== samples.stamp_ns[index] (" +
                              std::to_string(r.samples().stamp_ns(l.index())) + ")");
    }
    if (k > 0 && l.index() < r.labels(k - 1).index()) {
      return InvalidField(where + ".index", l.index(),
                          ">= the previous label's (" + std::to_string(r.labels(k - 1).index()) +
                              ")");
    }
  }
  return absl::OkStatus();
}

absl::Status ValidateExample(const pmon::v1::EventExample& e,
                             const pmon::v1::DatasetHeader& header) {
  bool known = false;
  for (const auto& n : header.event_names()) known = known || n == e.event();
  if (!known) {
    return InvalidField("event", "'" + e.event() + "'", "one of the header's event_names");
  }
  PMON_RETURN_IF_ERROR(ValidateBatch(e.samples()));
  const int n = e.samples().stamp_ns_size();
  if (e.onset_index() < 0 || e.onset_index() >= std::max(n, 1)) {
    return InvalidField("onset_index", e.onset_index(),
                        "0 <= onset_index < samples (" + std::to_string(n) + ")");
  }
  if (e.motion_start_index() < 0 || e.motion_start_index() > e.onset_index()) {
    return InvalidField("motion_start_index", e.motion_start_index(),
                        "0 <= motion_start_index <= onset_index (" +
                            std::to_string(e.onset_index()) + ")");
  }
  return absl::OkStatus();
}

std::vector<std::pair<std::string, int>> CountPerEvent(const Dataset& d) {
  std::vector<std::pair<std::string, int>> counts;
  for (const auto& n : d.header.event_names()) counts.emplace_back(n, 0);
  for (const auto& e : d.examples) {
    for (auto& [name, c] : counts) {
      if (name == e.event()) ++c;
    }
  }
  return counts;
}

absl::StatusOr<SignalRecord> ReadCsv(const fs::path& path, double sample_rate_hz) {
  std::ifstream in(path);
  if (!in) return absl::NotFoundError("cannot open " + path.string());
  std::string line;
  if (!std::getline(in, line)) return absl::InvalidArgumentError(path.string() + ": empty file");
  std::vector<std::string> names;
  {
    std::stringstream ss(line);
    std::string tok;
    while (std::getline(ss, tok, ',')) {
      while (!tok.empty() && (tok.back() == '\r' || tok.back() == ' ')) tok.pop_back();
      names.push_back(tok);
    }
  }
  static const char* kAll[] = {"stamp_ns", "fx", "fy",    "fz", "tx", "ty", "tz",
                               "x",        "y",  "theta", "vx", "vy", "wz"};
  std::vector<int> slot(names.size(), -1);
  bool seen[13] = {};
  for (std::size_t c = 0; c < names.size(); ++c) {
    for (int k = 0; k < 13; ++k) {
      if (names[c] == kAll[k]) {
        if (seen[k])
          return absl::InvalidArgumentError(path.string() + ": duplicate column " + names[c]);
        seen[k] = true;
        slot[c] = k;
      }
    }
    if (slot[c] < 0) {
      return absl::InvalidArgumentError(
          path.string() + ": unknown column '" + names[c] +
          "' (expected stamp_ns,fx,fy,fz,tx,ty,tz[,x,y,theta,vx,vy,wz])");
    }
  }
  for (int k = 0; k < 7; ++k) {
    if (!seen[k]) return absl::InvalidArgumentError(path.string() + ": missing column " + kAll[k]);
  }
  SignalRecord rec;
  rec.sample_rate_hz = sample_rate_hz;
  int row = 1;
  while (std::getline(in, line)) {
    ++row;
    if (line.empty() || line == "\r") continue;
    std::stringstream ss(line);
    std::string tok;
    Sample s;
    std::size_t c = 0;
    while (std::getline(ss, tok, ',')) {
      if (c >= names.size()) {
        return absl::InvalidArgumentError(path.string() + ": row " + std::to_string(row) +
                                          " has more fields than the header");
      }
      const int k = slot[c];
      const std::string at = path.string() + ": row " + std::to_string(row) + ": ";
      while (!tok.empty() && (tok.back() == '\r' || tok.back() == ' ')) tok.pop_back();
      char* end = nullptr;
      errno = 0;
      if (k == 0) {
        const long long v = std::strtoll(tok.c_str(), &end, 10);
        if (end == tok.c_str() || *end != '\0' || errno == ERANGE) {
          return absl::InvalidArgumentError(at + "stamp_ns = '" + tok +
                                            "'. Violated constraint: an integer in int64");
        }
        s.stamp_ns = v;
      } else {
        const double v = std::strtod(tok.c_str(), &end);
        if (end == tok.c_str() || *end != '\0') {
          return absl::InvalidArgumentError(at + names[c] + " = '" + tok + "' is not a number");
        }
        // A wrench value is a measurement: finite. A motion value (ground truth the log may not
        // have) is finite or nan, "not recorded" (WriteCsv writes absent motion so). Overflow
        // (1e400 reads as inf) is never a value.
        const bool missing_motion = k > 6 && std::isnan(v);
        if (!missing_motion && !std::isfinite(v)) {
          return absl::InvalidArgumentError(
              at + names[c] + " = '" + tok + "'. Violated constraint: " +
              (k <= 6 ? "finite" : "finite, or nan for not recorded"));
        }
        if (k <= 6) {
          s.wrench[k - 1] = v;
        } else {
          s.motion[k - 7] = v;
        }
      }
      ++c;
    }
    if (c != names.size()) {
      return absl::InvalidArgumentError(path.string() + ": row " + std::to_string(row) + " has " +
                                        std::to_string(c) + " fields, header has " +
                                        std::to_string(names.size()));
    }
    if (!rec.samples.empty() && s.stamp_ns <= rec.samples.back().stamp_ns) {
      return absl::InvalidArgumentError(path.string() + ": row " + std::to_string(row) +
                                        ": stamp_ns does not increase");
    }
    rec.samples.push_back(s);
  }
  return rec;
}

absl::Status WriteCsv(const fs::path& path, const SignalRecord& rec) {
  bool motion = false;
  for (const Sample& s : rec.samples) motion = motion || s.has_motion();
  std::ofstream out(path);
  if (!out) return absl::PermissionDeniedError("cannot write " + path.string());
  out << "stamp_ns,fx,fy,fz,tx,ty,tz";
  if (motion) out << ",x,y,theta,vx,vy,wz";
  out << "\n";
  out.precision(17);
  for (const Sample& s : rec.samples) {
    out << s.stamp_ns;
    for (double v : s.wrench) out << ',' << v;
    if (motion) {
      for (double v : s.motion) out << ',' << v;
    }
    out << '\n';
  }
  return out ? absl::OkStatus() : absl::InternalError("write failed for " + path.string());
}

absl::StatusOr<WindowSet> BuildWindows(const Dataset& dataset, const TaskModel& task,
                                       FeatureStage& stage, int pretrigger) {
  return BuildWindows(dataset, task, stage, pretrigger, WindowPlacement{});
}

int PlaceWindow(const pmon::v1::EventExample& e, std::span<const Sample> all,
                EventDetector& detector, const WindowPlacement& placement, int samples_needed) {
  detector.Reset();
  const int lo = e.onset_index() - placement.max_early_samples;
  // A later trigger than this would leave the feature stage too few samples.
  const int hi = std::min(e.onset_index() + placement.max_late_samples,
                          static_cast<int>(all.size()) - samples_needed);
  const int motion = e.motion_start_index();
  for (int k = 0; k < static_cast<int>(all.size()) && k <= hi; ++k) {
    if (k == motion && motion > 0) {
      detector.ReleaseHoldoff();
      detector.NotifyMotionStart();  // as the DEC's MotionStart on line (motion_blank_samples)
    }
    if (auto t = detector.Push(all[k]); t && k >= lo && k >= motion) return k;
  }
  return -1;
}

absl::StatusOr<WindowSet> BuildWindows(const Dataset& dataset, const TaskModel& task,
                                       FeatureStage& stage, int pretrigger,
                                       const WindowPlacement& placement, int* at_onset) {
  if (at_onset) *at_onset = 0;
  std::optional<EventDetector> detector;
  if (placement.detector != nullptr) {
    PMON_RETURN_IF_ERROR(ValidateDetectorConfig(*placement.detector));
    detector.emplace(*placement.detector);
  }
  // A stage that reads before the trigger (features.h samples_before) gets that much at least.
  pretrigger = std::max(pretrigger, stage.samples_before());
  const int before = stage.samples_before();
  WindowSet ws;
  const std::size_t n = dataset.examples.size();
  const std::size_t most = n * (1 + placement.extra_offsets.size());
  ws.samples.reserve(most);
  ws.features.reserve(most);
  ws.windows.reserve(most);
  const double rate = dataset.header.sample_rate_hz();
  for (std::size_t i = 0; i < n; ++i) {
    const auto& e = dataset.examples[i];
    const int event = task.EventIndex(e.event());
    if (event < 0) {
      return absl::InvalidArgumentError("example " + std::to_string(i) + " ('" + e.id() +
                                        "'): event '" + e.event() + "' is not in task '" +
                                        task.name() + "'");
    }
    std::vector<Sample> all = ToSamples(e.samples());
    int event_start = e.onset_index();
    if (detector) {
      const int found = PlaceWindow(e, all, *detector, placement, stage.samples_needed());
      if (found >= 0) {
        event_start = found;
      } else if (at_onset) {
        ++*at_onset;
      }
    }
    const int start = std::max(0, event_start - pretrigger);
    const int have = static_cast<int>(all.size()) - event_start;
    if (event_start < before) {
      return absl::InvalidArgumentError(
          "example " + std::to_string(i) + " ('" + e.id() + "'): " + std::to_string(event_start) +
          " samples before the onset, the feature stage needs " + std::to_string(before));
    }
    if (have < stage.samples_needed()) {
      return absl::InvalidArgumentError("example " + std::to_string(i) + " ('" + e.id() +
                                        "'): " + std::to_string(have) +
                                        " samples from the onset, the feature stage needs " +
                                        std::to_string(stage.samples_needed()));
    }
    auto emit = [&](int from, int first, const std::string& id) {
      std::vector<Sample> window(all.begin() + first, all.begin() + from + stage.samples_needed());
      FeatureMatrix f =
          stage.Compute(std::span<const Sample>(window).subspan(from - first - before));
      ws.samples.push_back(std::move(window));
      ws.features.push_back(std::move(f));
      ws.ids.push_back(id);
      LabelledWindow lw;
      lw.event = event;
      lw.window.samples = ws.samples.back();
      lw.window.onset_index = from - first;
      lw.window.sample_rate_hz = rate;
      lw.window.features = ws.features.back().view();
      ws.windows.push_back(lw);
    };
    emit(event_start, start, e.id());
    // Shifted copies (training-set augmentation), where the record holds them whole.
    for (int off : placement.extra_offsets) {
      const int from = event_start + off;
      if (off == 0 || from - pretrigger < 0 || from - before < 0 ||
          from + stage.samples_needed() > static_cast<int>(all.size())) {
        continue;
      }
      emit(from, from - pretrigger, e.id() + (off > 0 ? "@+" : "@") + std::to_string(off));
    }
  }
  return ws;
}

}  // namespace pmon
