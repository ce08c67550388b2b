#include "pmon/logs/text_log.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>

namespace pmon::logs {
namespace fs = std::filesystem;

namespace {

std::string Lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

// absl::StrCat of this abseil does not take std::string_view pieces; messages are built here.
template <class... A>
std::string Cat(const A&... a) {
  std::ostringstream os;
  (os << ... << a);
  return os.str();
}

struct Named {
  const char* name;
  Column column;
};
constexpr Named kColumnNames[] = {
    {"-", Column::kSkip},     {"t", Column::kTime},      {"time", Column::kTime},
    {"stamp", Column::kTime}, {"trial", Column::kTrial}, {"fx", Column::kFx},
    {"fy", Column::kFy},      {"fz", Column::kFz},       {"tx", Column::kTx},
    {"ty", Column::kTy},      {"tz", Column::kTz},       {"mx", Column::kTx},
    {"my", Column::kTy},      {"mz", Column::kTz},       {"x", Column::kX},
    {"y", Column::kY},        {"theta", Column::kTheta}, {"vx", Column::kVx},
    {"vy", Column::kVy},      {"wz", Column::kWz}};

const char* ColumnName(Column c) {
  for (const Named& n : kColumnNames) {
    if (n.column == c) return n.name;
  }
  return "?";
}

absl::StatusOr<std::string> ReadWhole(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError("cannot open " + path.string());
  std::string text;
  in.seekg(0, std::ios::end);
  text.resize(static_cast<std::size_t>(in.tellg()));
  in.seekg(0);
  in.read(text.data(), static_cast<std::streamsize>(text.size()));
  return text;
}

// Lines of a text, without their terminators; `number` counts from 1.
class LineReader {
 public:
  explicit LineReader(std::string_view text) : text_(text) {}
  bool Next(std::string_view* line) {
    if (pos_ >= text_.size()) return false;
    const std::size_t end = text_.find('\n', pos_);
    const std::size_t stop = end == std::string_view::npos ? text_.size() : end;
    *line = text_.substr(pos_, stop - pos_);
    if (!line->empty() && line->back() == '\r') line->remove_suffix(1);
    pos_ = stop + 1;
    ++number_;
    return true;
  }
  int number() const { return number_; }

 private:
  std::string_view text_;
  std::size_t pos_ = 0;
  int number_ = 0;
};

bool Blank(std::string_view line) {
  for (char c : line) {
    if (c != ' ' && c != '\t') return false;
  }
  return true;
}

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

char DetectDelimiter(std::string_view line) {
  if (line.find(',') != std::string_view::npos) return ',';
  if (line.find('\t') != std::string_view::npos) return '\t';
  return ' ';
}

// Splits into `out` (cleared; views into `line`).
void Split(std::string_view line, char delimiter, std::vector<std::string_view>* out) {
  out->clear();
  if (delimiter == ' ') {
    std::size_t i = 0;
    while (i < line.size()) {
      while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
      if (i >= line.size()) break;
      const std::size_t start = i;
      while (i < line.size() && line[i] != ' ' && line[i] != '\t') ++i;
      out->push_back(line.substr(start, i - start));
    }
    return;
  }
  std::size_t start = 0;
  for (;;) {
    const std::size_t end = line.find(delimiter, start);
    out->push_back(Trim(line.substr(start, end == std::string_view::npos ? end : end - start)));
    if (end == std::string_view::npos) break;
    start = end + 1;
  }
}

bool ParseDouble(std::string_view s, double* v) {
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  if (s.empty()) return false;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), *v);
  return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

// Stamps beyond ±4e18 ns (about ±126 years from zero) are refused, so the difference of any two
// accepted stamps fits in int64.
constexpr std::int64_t kMaxStampNs = 4'000'000'000'000'000'000;

// A decimal time in `unit` to integer nanoseconds, exactly when it has no exponent. False when
// `s` is not a time or lies outside ±kMaxStampNs.
bool ParseStamp(std::string_view s, TimeUnit unit, std::int64_t* ns) {
  const std::int64_t scale = NanosPerUnit(unit);
  if (s.find_first_of("eE") != std::string_view::npos) {
    double v = 0;
    if (!ParseDouble(s, &v) || !std::isfinite(v)) return false;
    const double scaled = v * static_cast<double>(scale);
    if (!(std::fabs(scaled) <= static_cast<double>(kMaxStampNs))) return false;
    *ns = std::llround(scaled);
    return true;
  }
  bool negative = false;
  if (!s.empty() && (s.front() == '-' || s.front() == '+')) {
    negative = s.front() == '-';
    s.remove_prefix(1);
  }
  const std::size_t dot = s.find('.');
  const std::string_view whole = s.substr(0, dot);
  const std::string_view frac = dot == std::string_view::npos ? "" : s.substr(dot + 1);
  if (whole.empty() && frac.empty()) return false;
  std::int64_t w = 0;
  if (!whole.empty()) {
    const auto r = std::from_chars(whole.data(), whole.data() + whole.size(), w);
    if (r.ec != std::errc() || r.ptr != whole.data() + whole.size()) return false;
  }
  // Digits below one nanosecond round half up.
  const int allowed = unit == TimeUnit::kSeconds ? 9 : unit == TimeUnit::kMilliseconds ? 6 : 0;
  std::int64_t f = 0;
  int used = 0;
  bool round_up = false;
  for (char c : frac) {
    if (c < '0' || c > '9') return false;
    if (used < allowed) {
      f = f * 10 + (c - '0');
    } else if (used == allowed) {
      round_up = c >= '5';
    }
    ++used;
  }
  for (; used < allowed; ++used) f *= 10;
  std::int64_t whole_ns = 0;
  if (__builtin_mul_overflow(w, scale, &whole_ns)) return false;
  if (__builtin_add_overflow(whole_ns, f + (round_up ? 1 : 0), ns)) return false;
  if (*ns > kMaxStampNs || *ns < -kMaxStampNs) return false;
  if (negative) *ns = -*ns;
  return true;
}

std::string Where(const fs::path& path, int line, int column, std::string_view name) {
  return Cat(path.filename().string(), ":", line, ":", column, " (", name, ")");
}

// Rate, jitter and gaps of one trial; errors name the line.
absl::Status MeasureRate(const fs::path& path, int time_column, const TextLogOptions& o,
                         TrialSamples& t) {
  const std::string what = t.trial.empty() ? "" : " of trial '" + t.trial + "'";
  if (t.samples.empty()) {
    return absl::InvalidArgumentError(
        Cat(path.filename().string(), ": no samples", what, " (empty trial)"));
  }
  if (t.samples.size() < 2) {
    return absl::InvalidArgumentError(
        Cat(path.filename().string(), ":", t.lines[0], ": a single sample", what,
            "; the rate cannot be measured from fewer than two stamps"));
  }
  std::vector<std::int64_t> d(t.samples.size() - 1);
  for (std::size_t i = 1; i < t.samples.size(); ++i) {
    d[i - 1] = t.samples[i].stamp_ns - t.samples[i - 1].stamp_ns;
  }
  std::vector<std::int64_t> sorted = d;
  std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
  const std::int64_t period = sorted[sorted.size() / 2];
  t.rate.period_ns = period;
  t.rate.rate_hz = 1e9 / static_cast<double>(period);
  std::int64_t longest = 0;
  for (std::size_t i = 0; i < d.size(); ++i) {
    const double r = static_cast<double>(d[i]) / static_cast<double>(period);
    const double k = std::max(1.0, std::round(r));
    const double dev = std::abs(r - k);
    if (dev > o.max_jitter) {
      std::ostringstream os;
      os << Where(path, t.lines[i + 1], time_column, "t") << ": interval " << d[i] * 1e-9
         << " s is " << r << " periods of the measured " << period * 1e-9 << " s ("
         << t.rate.rate_hz << " Hz)" << what << ". Violated constraint: within " << o.max_jitter
         << " periods of a whole number (a constant rate; pmon does not resample)";
      return absl::InvalidArgumentError(os.str());
    }
    t.rate.max_jitter = std::max(t.rate.max_jitter, dev);
    if (k >= 2) {
      ++t.rate.gaps;
      t.rate.missing += static_cast<std::int64_t>(k) - 1;
      if (d[i] > longest) {
        longest = d[i];
        t.rate.max_gap_line = t.lines[i + 1];
      }
    }
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<TimeUnit> ParseTimeUnit(std::string_view name) {
  if (name == "s") return TimeUnit::kSeconds;
  if (name == "ms") return TimeUnit::kMilliseconds;
  if (name == "ns") return TimeUnit::kNanoseconds;
  return absl::InvalidArgumentError(
      Cat("--time-unit = '", name, "'. Violated constraint: one of s ms ns"));
}

const char* TimeUnitName(TimeUnit unit) {
  switch (unit) {
    case TimeUnit::kSeconds:
      return "s";
    case TimeUnit::kMilliseconds:
      return "ms";
    case TimeUnit::kNanoseconds:
      return "ns";
  }
  return "?";
}

std::int64_t NanosPerUnit(TimeUnit unit) {
  switch (unit) {
    case TimeUnit::kSeconds:
      return 1'000'000'000;
    case TimeUnit::kMilliseconds:
      return 1'000'000;
    case TimeUnit::kNanoseconds:
      return 1;
  }
  return 1;
}

absl::StatusOr<double> ForceScale(std::string_view unit) {
  if (unit == "N") return 1.0;
  if (unit == "kN") return 1e3;
  if (unit == "lbf") return 4.4482216152605;
  return absl::InvalidArgumentError(
      Cat("--force-unit = '", unit, "'. Violated constraint: one of N kN lbf"));
}

absl::StatusOr<double> TorqueScale(std::string_view unit) {
  if (unit == "Nm") return 1.0;
  if (unit == "Nmm") return 1e-3;
  if (unit == "kNm") return 1e3;
  if (unit == "lbfin") return 0.1129848290276167;
  if (unit == "lbfft") return 1.3558179483314004;
  return absl::InvalidArgumentError(
      Cat("--torque-unit = '", unit, "'. Violated constraint: one of Nm Nmm kNm lbfin lbfft"));
}

absl::StatusOr<Column> ParseColumnName(std::string_view name) {
  const std::string lower = Lower(Trim(name));
  for (const Named& n : kColumnNames) {
    if (lower == n.name) return n.column;
  }
  return absl::InvalidArgumentError(Cat(
      "column '", name,
      "' is not known. Violated constraint: one of t fx fy fz tx ty tz (mx my mz) x y theta vx vy "
      "wz trial, or - to skip it"));
}

absl::StatusOr<std::vector<Column>> ParseColumnList(std::string_view list) {
  std::vector<std::string_view> names;
  Split(list, DetectDelimiter(list), &names);
  std::vector<Column> out;
  bool time = false;
  for (std::string_view n : names) {
    auto c = ParseColumnName(n);
    if (!c.ok()) return c.status();
    if (*c != Column::kSkip && std::find(out.begin(), out.end(), *c) != out.end()) {
      return absl::InvalidArgumentError(Cat("columns '", list, "': '", n, "' is given twice"));
    }
    time = time || *c == Column::kTime;
    out.push_back(*c);
  }
  if (!time) {
    return absl::InvalidArgumentError(
        Cat("columns '", list, "': no time column. Violated constraint: one column is t"));
  }
  return out;
}

absl::StatusOr<TextLog> ReadTextLog(const fs::path& path, const TextLogOptions& o) {
  auto text = ReadWhole(path);
  if (!text.ok()) return text.status();
  LineReader lines(*text);
  std::string_view line;
  while (lines.Next(&line) && (Blank(line) || line.front() == '#')) {
  }
  if (lines.number() == 0 || Blank(line)) {
    return absl::InvalidArgumentError(path.filename().string() + ": no samples (empty file)");
  }
  TextLog log;
  log.delimiter = DetectDelimiter(line);
  std::vector<std::string_view> fields;
  Split(line, log.delimiter, &fields);
  double probe = 0;
  std::int64_t probe_ns = 0;
  log.had_header =
      !ParseStamp(fields[0], TimeUnit::kNanoseconds, &probe_ns) && !ParseDouble(fields[0], &probe);
  if (log.had_header && o.columns.empty()) {
    std::string names;
    for (std::string_view f : fields)
      names += std::string(names.empty() ? "" : ",") + std::string(f);
    auto cols = ParseColumnList(names);
    if (!cols.ok()) {
      return absl::InvalidArgumentError(Cat(path.filename().string(), ":", lines.number(),
                                            ": header: ", cols.status().message()));
    }
    log.columns = *std::move(cols);
  } else if (!o.columns.empty()) {
    log.columns = o.columns;
  } else {
    return absl::InvalidArgumentError(Cat(path.filename().string(), ":", lines.number(),
                                          ": no header line and no --columns: say what each column "
                                          "holds (e.g. t,fx,fy,fz,tx,ty,tz)"));
  }
  int time_column = 0;
  for (std::size_t c = 0; c < log.columns.size(); ++c) {
    if (log.columns[c] == Column::kTime) time_column = static_cast<int>(c) + 1;
  }
  std::map<std::string, std::size_t, std::less<>> trial_index;
  auto trial_of = [&](std::string_view name) -> TrialSamples& {
    auto it = trial_index.find(name);
    if (it == trial_index.end()) {
      it = trial_index.emplace(std::string(name), log.trials.size()).first;
      log.trials.push_back(TrialSamples{std::string(name), {}, {}, {}});
      log.trials.back().samples.reserve(text->size() / 48);
      log.trials.back().lines.reserve(text->size() / 48);
    }
    return log.trials[it->second];
  };
  const bool has_trial =
      std::find(log.columns.begin(), log.columns.end(), Column::kTrial) != log.columns.end();
  if (!has_trial) trial_of("");
  bool first = !log.had_header;
  for (;;) {
    if (!first) {
      if (!lines.Next(&line)) break;
      if (Blank(line) || line.front() == '#') continue;
      Split(line, log.delimiter, &fields);
    }
    first = false;
    const int ln = lines.number();
    if (fields.size() != log.columns.size()) {
      return absl::InvalidArgumentError(Cat(
          path.filename().string(), ":", ln, ":", std::min(fields.size(), log.columns.size()) + 1,
          ": ", fields.size(), " fields, expected ", log.columns.size(),
          fields.size() < log.columns.size() ? " (a missing column)" : " (an extra column)"));
    }
    Sample s;
    std::string_view trial;
    for (std::size_t c = 0; c < fields.size(); ++c) {
      const Column col = log.columns[c];
      const int cn = static_cast<int>(c) + 1;
      if (col == Column::kSkip) continue;
      if (col == Column::kTrial) {
        trial = fields[c];
        continue;
      }
      if (col == Column::kTime) {
        if (!ParseStamp(fields[c], o.time_unit, &s.stamp_ns)) {
          return absl::InvalidArgumentError(Cat(Where(path, ln, cn, "t"), ": '", fields[c],
                                                "' is not a time in ", TimeUnitName(o.time_unit),
                                                " within ±4e18 ns"));
        }
        continue;
      }
      double v = 0;
      if (!ParseDouble(fields[c], &v)) {
        return absl::InvalidArgumentError(
            Cat(Where(path, ln, cn, ColumnName(col)), ": '", fields[c], "' is not a number"));
      }
      if (!std::isfinite(v)) {
        return absl::InvalidArgumentError(Cat(
            Where(path, ln, cn, ColumnName(col)), ": '", fields[c],
            "'. Violated constraint: finite (an axis the sensor does not measure is left out of "
            "the columns, and is then NaN throughout)"));
      }
      const int k = static_cast<int>(col) - static_cast<int>(Column::kFx);
      if (k < 3) {
        s.wrench[k] = v * o.force_scale;
      } else if (k < 6) {
        s.wrench[k] = v * o.torque_scale;
      } else {
        s.motion[k - 6] = v;
      }
    }
    TrialSamples& t = trial_of(trial);
    if (!t.samples.empty() && s.stamp_ns <= t.samples.back().stamp_ns) {
      return absl::InvalidArgumentError(
          Cat(Where(path, ln, time_column, "t"), ": time ", FormatStamp(s.stamp_ns, o.time_unit),
              t.trial.empty() ? "" : " of trial '" + t.trial + "'",
              " is not after the previous sample's ",
              FormatStamp(t.samples.back().stamp_ns, o.time_unit), " (line ", t.lines.back(),
              "). Violated constraint: time strictly increases (no reordering, no duplicates)"));
    }
    t.samples.push_back(s);
    t.lines.push_back(ln);
  }
  for (TrialSamples& t : log.trials) {
    if (absl::Status st = MeasureRate(path, time_column, o, t); !st.ok()) return st;
  }
  return log;
}

absl::StatusOr<std::vector<Label>> ReadLabels(const fs::path& path, TimeUnit unit) {
  auto text = ReadWhole(path);
  if (!text.ok()) return text.status();
  LineReader lines(*text);
  std::string_view line;
  while (lines.Next(&line) && Blank(line)) {
  }
  const std::string file = path.filename().string();
  if (lines.number() == 0 || Blank(line)) {
    return absl::InvalidArgumentError(file + ": empty labels file (expected a header time,state)");
  }
  const char delimiter = DetectDelimiter(line);
  std::vector<std::string_view> fields;
  Split(line, delimiter, &fields);
  int c_trial = -1, c_time = -1, c_state = -1, c_event = -1;
  for (std::size_t c = 0; c < fields.size(); ++c) {
    const std::string n = Lower(fields[c]);
    const int ci = static_cast<int>(c);
    if (n == "trial") {
      c_trial = ci;
    } else if (n == "time" || n == "t") {
      c_time = ci;
    } else if (n == "state" || n == "phase") {
      c_state = ci;
    } else if (n == "event") {
      c_event = ci;
    } else {
      return absl::InvalidArgumentError(Cat(file, ":", lines.number(), ":", c + 1,
                                            ": header column '", fields[c],
                                            "'. Violated constraint: the header is time,state or "
                                            "time,event (optionally trial first)"));
    }
  }
  if (c_time < 0 || (c_state < 0) == (c_event < 0)) {
    return absl::InvalidArgumentError(
        Cat(file, ":", lines.number(), ": header '", line,
            "'. Violated constraint: a time column and one of state or event"));
  }
  std::vector<Label> out;
  while (lines.Next(&line)) {
    if (Blank(line)) continue;
    Split(line, delimiter, &fields);
    const int ln = lines.number();
    const int need = 1 + std::max({c_trial, c_time, c_state, c_event});
    if (static_cast<int>(fields.size()) != need) {
      return absl::InvalidArgumentError(
          Cat(file, ":", ln, ": ", fields.size(), " fields, expected ", need));
    }
    Label l;
    l.line = ln;
    if (!ParseStamp(fields[c_time], unit, &l.stamp_ns)) {
      return absl::InvalidArgumentError(Cat(file, ":", ln, ":", c_time + 1, " (time): '",
                                            fields[c_time], "' is not a time in ",
                                            TimeUnitName(unit)));
    }
    const int c_name = c_state >= 0 ? c_state : c_event;
    if (fields[c_name].empty()) {
      return absl::InvalidArgumentError(
          Cat(file, ":", ln, ":", c_name + 1, ": empty ", c_state >= 0 ? "state" : "event"));
    }
    (c_state >= 0 ? l.state : l.event) = std::string(fields[c_name]);
    if (c_trial >= 0) l.trial = std::string(fields[c_trial]);
    if (!out.empty() && out.back().trial == l.trial && l.stamp_ns < out.back().stamp_ns) {
      return absl::InvalidArgumentError(Cat(file, ":", ln, ":", c_time + 1,
                                            " (time): ", fields[c_time],
                                            " is before the previous label (line ", out.back().line,
                                            "). Violated constraint: labels in time order"));
    }
    out.push_back(std::move(l));
  }
  return out;
}

std::string FormatStamp(std::int64_t ns, TimeUnit unit) {
  const std::int64_t scale = NanosPerUnit(unit);
  if (scale == 1) return std::to_string(ns);
  const bool negative = ns < 0;
  const std::uint64_t a = negative ? -static_cast<std::uint64_t>(ns) : ns;
  const int digits = unit == TimeUnit::kSeconds ? 9 : 6;
  std::string frac = std::to_string(a % scale);
  frac.insert(0, digits - frac.size(), '0');
  return Cat(negative ? "-" : "", a / scale, ".", frac);
}

}  // namespace pmon::logs
