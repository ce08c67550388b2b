#include "pmon/hmm/model_io.h"

#include <cerrno>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>

#include "pmon/framework/atomic_file.h"
#include "pmon/framework/status.h"

namespace pmon::hmm {
namespace {

using Json = nlohmann::json;

absl::StatusOr<Vector> ReadVector(const Json& j, const std::string& field, int size) {
  if (!j.is_array()) return InvalidField(field, j.dump(), "an array of numbers");
  if (static_cast<int>(j.size()) != size) {
    return InvalidField(field + " (length)", j.size(), std::to_string(size) + " entries");
  }
  Vector v(size);
  for (int i = 0; i < size; ++i) {
    if (!j[i].is_number()) {
      return InvalidField(field + "[" + std::to_string(i) + "]", j[i].dump(), "a number");
    }
    v[i] = j[i].get<double>();
  }
  return v;
}

// A size: an integer in [1, INT_MAX], read whole (a get<int> would read 2^32 + 2 as 2).
absl::StatusOr<int> ReadCount(const Json& j, const char* field) {
  constexpr std::int64_t kMax = std::numeric_limits<int>::max();
  const bool fits = j.is_number_unsigned()  ? j.get<std::uint64_t>() >= 1 &&
                                                  j.get<std::uint64_t>() <= std::uint64_t{kMax}
                    : j.is_number_integer() ? j.get<std::int64_t>() >= 1 && j.get<std::int64_t>() <= kMax
                                            : false;
  if (!fits) return InvalidField(field, j.dump(), "an integer in [1, 2147483647]");
  return static_cast<int>(j.get<std::int64_t>());
}

absl::StatusOr<Matrix> ReadMatrix(const Json& j, const std::string& field, int rows, int cols) {
  if (!j.is_array()) return InvalidField(field, j.dump().substr(0, 40), "an array of rows");
  if (static_cast<int>(j.size()) != rows) {
    return InvalidField(field + " (rows)", j.size(), std::to_string(rows) + " rows");
  }
  Matrix m(rows, cols);
  for (int r = 0; r < rows; ++r) {
    PMON_ASSIGN_OR_RETURN(Vector row,
                          ReadVector(j[r], field + "[" + std::to_string(r) + "]", cols));
    m.row(r) = row.transpose();
  }
  return m;
}

Json VectorJson(const Vector& v) {
  return Json(std::vector<double>(v.data(), v.data() + v.size()));
}
Json MatrixJson(const Matrix& m) {
  Json rows = Json::array();
  for (int r = 0; r < m.rows(); ++r) rows.push_back(VectorJson(m.row(r).transpose()));
  return rows;
}

}  // namespace

std::string ModelToJson(const GaussianHmm& m) {
  Json j;
  j["format"] = kModelFormat;
  j["states"] = m.states();
  j["dim"] = m.dim();
  j["start"] = VectorJson(m.start);
  j["transitions"] = MatrixJson(m.transitions);
  if (m.has_final()) j["final"] = VectorJson(m.final);
  Json means = Json::array(), covs = Json::array();
  for (int i = 0; i < m.states(); ++i) {
    means.push_back(VectorJson(m.means[i]));
    covs.push_back(MatrixJson(m.covariances[i]));
  }
  j["means"] = means;
  j["covariances"] = covs;
  return j.dump();
}

absl::StatusOr<GaussianHmm> ModelFromJson(std::string_view text) {
  const Json j = Json::parse(text, nullptr, false);
  if (j.is_discarded()) return absl::InvalidArgumentError("model: not valid JSON");
  if (!j.is_object()) return InvalidField("model", j.type_name(), "a JSON object");
  static const char* kKeys[] = {"format",      "states", "dim",   "start",
                                "transitions", "final",  "means", "covariances"};
  for (const auto& [key, value] : j.items()) {
    if (std::find(std::begin(kKeys), std::end(kKeys), key) == std::end(kKeys)) {
      return InvalidField("model." + key, "(present)", "a known key");
    }
  }
  if (!j.contains("format") || j["format"] != kModelFormat) {
    return InvalidField("format", j.value("format", Json("(missing)")).dump(),
                        std::string("\"") + kModelFormat + "\"");
  }
  for (const char* k : {"states", "dim", "start", "transitions", "means", "covariances"}) {
    if (!j.contains(k)) return InvalidField(k, "(missing)", "required");
  }
  PMON_ASSIGN_OR_RETURN(const int n, ReadCount(j["states"], "states"));
  PMON_ASSIGN_OR_RETURN(const int d, ReadCount(j["dim"], "dim"));
  GaussianHmm m;
  PMON_ASSIGN_OR_RETURN(m.start, ReadVector(j["start"], "start", n));
  PMON_ASSIGN_OR_RETURN(m.transitions, ReadMatrix(j["transitions"], "transitions", n, n));
  if (j.contains("final")) {
    PMON_ASSIGN_OR_RETURN(m.final, ReadVector(j["final"], "final", n));
  }
  if (!j["means"].is_array() || static_cast<int>(j["means"].size()) != n) {
    return InvalidField("means (rows)", j["means"].is_array() ? j["means"].size() : 0,
                        std::to_string(n) + " rows");
  }
  if (!j["covariances"].is_array() || static_cast<int>(j["covariances"].size()) != n) {
    return InvalidField("covariances (count)",
                        j["covariances"].is_array() ? j["covariances"].size() : 0,
                        std::to_string(n) + " matrices");
  }
  for (int i = 0; i < n; ++i) {
    PMON_ASSIGN_OR_RETURN(Vector mu,
                          ReadVector(j["means"][i], "means[" + std::to_string(i) + "]", d));
    m.means.push_back(std::move(mu));
    PMON_ASSIGN_OR_RETURN(
        Matrix c, ReadMatrix(j["covariances"][i], "covariances[" + std::to_string(i) + "]", d, d));
    m.covariances.push_back(std::move(c));
  }
  PMON_RETURN_IF_ERROR(Validate(m));
  return m;
}

absl::StatusOr<GaussianHmm> ReadModel(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError("cannot open model file " + path.string());
  std::stringstream ss;
  ss << in.rdbuf();
  auto m = ModelFromJson(ss.str());
  if (!m.ok())
    return absl::Status(m.status().code(),
                        path.string() + ": " + std::string(m.status().message()));
  return m;
}

absl::Status WriteModel(const std::filesystem::path& path, const GaussianHmm& model) {
  return WriteFileAtomically(path, ModelToJson(model) + "\n");
}

absl::StatusOr<SequenceSet> ReadSequencesCsv(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) return absl::NotFoundError("cannot open sequences file " + path.string());
  std::string line;
  if (!std::getline(in, line)) return absl::InvalidArgumentError(path.string() + ": empty file");
  // Header: sequence,x0,...,x{D-1}
  std::vector<std::string> names;
  {
    std::stringstream hs(line);
    std::string cell;
    while (std::getline(hs, cell, ',')) {
      while (!cell.empty() && (cell.back() == '\r' || cell.back() == ' ')) cell.pop_back();
      names.push_back(cell);
    }
  }
  if (names.size() < 2 || names[0] != "sequence") {
    return absl::InvalidArgumentError(path.string() + ":1: header must be sequence,x0,...,x{D-1}");
  }
  const int d = static_cast<int>(names.size()) - 1;
  for (int i = 0; i < d; ++i) {
    if (names[i + 1] != "x" + std::to_string(i)) {
      return absl::InvalidArgumentError(path.string() + ":1: column " + std::to_string(i + 2) +
                                        " is '" + names[i + 1] + "', expected 'x" +
                                        std::to_string(i) + "'");
    }
  }
  std::vector<double> values;
  std::vector<int> offsets{0};
  std::string current;
  int frames = 0, line_no = 1;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    const auto comma = line.find(',');
    if (comma == std::string::npos) {
      return absl::InvalidArgumentError(path.string() + ":" + std::to_string(line_no) +
                                        ": expected " + std::to_string(d + 1) + " columns");
    }
    const std::string label = line.substr(0, comma);
    if (frames > 0 && label != current) offsets.push_back(frames);
    current = label;
    const char* p = line.c_str() + comma + 1;
    for (int i = 0; i < d; ++i) {
      char* end = nullptr;
      errno = 0;
      const double v = std::strtod(p, &end);
      if (end == p || errno == ERANGE || !std::isfinite(v)) {
        return absl::InvalidArgumentError(path.string() + ":" + std::to_string(line_no) + ": x" +
                                          std::to_string(i) + " is not a finite number");
      }
      values.push_back(v);
      p = end;
      if (i + 1 < d) {
        if (*p != ',') {
          return absl::InvalidArgumentError(path.string() + ":" + std::to_string(line_no) +
                                            ": expected " + std::to_string(d + 1) + " columns");
        }
        ++p;
      }
    }
    while (*p == ' ') ++p;
    if (*p != '\0') {
      return absl::InvalidArgumentError(path.string() + ":" + std::to_string(line_no) +
                                        ": more than " + std::to_string(d + 1) + " columns");
    }
    ++frames;
  }
  if (frames == 0) return absl::InvalidArgumentError(path.string() + ": no frames");
  offsets.push_back(frames);
  SequenceSet set;
  set.frames = Eigen::Map<const Matrix>(values.data(), d, frames);
  set.offsets = std::move(offsets);
  return set;
}

absl::Status WriteSequencesCsv(const std::filesystem::path& path, const SequenceSet& data) {
  std::ofstream out(path);
  if (!out) return absl::PermissionDeniedError("cannot write " + path.string());
  out << "sequence";
  for (int i = 0; i < data.dim(); ++i) out << ",x" << i;
  out << "\n";
  char buf[32];
  for (int s = 0; s < data.size(); ++s) {
    for (int f = data.offsets[s]; f < data.offsets[s + 1]; ++f) {
      out << s;
      for (int i = 0; i < data.dim(); ++i) {
        std::snprintf(buf, sizeof(buf), ",%.17g", data.frames(i, f));
        out << buf;
      }
      out << "\n";
    }
  }
  if (!out) return absl::DataLossError("write failed: " + path.string());
  return absl::OkStatus();
}

}  // namespace pmon::hmm
