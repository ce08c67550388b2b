#include "pmon/framework/options.h"

#include <google/protobuf/struct.pb.h>
#include <google/protobuf/util/json_util.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

namespace pmon {
namespace {

namespace pb = google::protobuf;

std::string Number(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

std::string Join(std::string_view where, std::string_view field) {
  if (where.empty()) return std::string(field);
  if (field.empty()) return std::string(where);
  return std::string(where) + "." + std::string(field);
}

std::string ValueText(const pb::Value& v) {
  std::string out;
  if (!pb::util::MessageToJsonString(v, &out).ok()) return "?";
  return out;
}

const char* JsonKind(const pb::Value& v) {
  switch (v.kind_case()) {
    case pb::Value::kNullValue:
      return "null";
    case pb::Value::kNumberValue:
      return "a number";
    case pb::Value::kStringValue:
      return "a string";
    case pb::Value::kBoolValue:
      return "a bool";
    case pb::Value::kStructValue:
      return "an object";
    case pb::Value::kListValue:
      return "a list";
    default:
      return "nothing";
  }
}

std::string FieldNames(const pb::Descriptor* d) {
  std::string s;
  for (int i = 0; i < d->field_count(); ++i) s += (i ? " " : "") + d->field(i)->name();
  return s;
}

absl::Status CheckStruct(const pb::Struct& s, const pb::Descriptor* d, std::string_view where,
                         const std::string& path);

absl::Status CheckValue(const pb::FieldDescriptor* f, const pb::Value& v, std::string_view where,
                        const std::string& path) {
  if (v.kind_case() == pb::Value::kNullValue)
    return absl::OkStatus();  // unset, as protobuf reads it
  auto wrong = [&](std::string_view rule) {
    return InvalidOption(where, path, ValueText(v), rule);
  };
  switch (f->cpp_type()) {
    case pb::FieldDescriptor::CPPTYPE_INT32:
    case pb::FieldDescriptor::CPPTYPE_INT64:
    case pb::FieldDescriptor::CPPTYPE_UINT32:
    case pb::FieldDescriptor::CPPTYPE_UINT64: {
      if (v.kind_case() != pb::Value::kNumberValue) return wrong("an integer");
      const double x = v.number_value();
      double lo = 0, hi = 0;
      switch (f->cpp_type()) {
        case pb::FieldDescriptor::CPPTYPE_INT32:
          lo = std::numeric_limits<std::int32_t>::min();
          hi = std::numeric_limits<std::int32_t>::max();
          break;
        case pb::FieldDescriptor::CPPTYPE_UINT32:
          hi = std::numeric_limits<std::uint32_t>::max();
          break;
        case pb::FieldDescriptor::CPPTYPE_INT64:
          lo = -9.007199254740992e15;
          hi = 9.007199254740992e15;
          break;
        default:
          hi = 9.007199254740992e15;
          break;  // exactly representable in a JSON number
      }
      if (x != std::floor(x) || x < lo || x > hi) {
        return wrong(lo < 0 ? "an integer" : "an integer >= 0");
      }
      return absl::OkStatus();
    }
    case pb::FieldDescriptor::CPPTYPE_DOUBLE:
    case pb::FieldDescriptor::CPPTYPE_FLOAT:
      return v.kind_case() == pb::Value::kNumberValue ? absl::OkStatus() : wrong("a number");
    case pb::FieldDescriptor::CPPTYPE_BOOL:
      return v.kind_case() == pb::Value::kBoolValue ? absl::OkStatus() : wrong("true or false");
    case pb::FieldDescriptor::CPPTYPE_STRING:
      return v.kind_case() == pb::Value::kStringValue ? absl::OkStatus() : wrong("a string");
    case pb::FieldDescriptor::CPPTYPE_ENUM: {
      const pb::EnumDescriptor* e = f->enum_type();
      if (v.kind_case() == pb::Value::kStringValue && e->FindValueByName(v.string_value()))
        return absl::OkStatus();
      if (v.kind_case() == pb::Value::kNumberValue &&
          v.number_value() == std::floor(v.number_value()) && std::abs(v.number_value()) < 1e9 &&
          e->FindValueByNumber(static_cast<int>(v.number_value())))
        return absl::OkStatus();
      std::string names = "one of ";
      for (int i = 0; i < e->value_count(); ++i) names += (i ? ", " : "") + e->value(i)->name();
      return wrong(names);
    }
    case pb::FieldDescriptor::CPPTYPE_MESSAGE: {
      const pb::Descriptor* m = f->message_type();
      const std::string& name = m->full_name();
      if (name == "google.protobuf.Value") return absl::OkStatus();
      if (name == "google.protobuf.ListValue")
        return v.kind_case() == pb::Value::kListValue ? absl::OkStatus() : wrong("a list");
      if (v.kind_case() != pb::Value::kStructValue) return wrong("an object");
      if (name == "google.protobuf.Struct") return absl::OkStatus();
      if (name.rfind("google.protobuf.", 0) == 0) return absl::OkStatus();  // protobuf checks WKTs
      return CheckStruct(v.struct_value(), m, where, path);
    }
  }
  return absl::OkStatus();
}

absl::Status CheckStruct(const pb::Struct& s, const pb::Descriptor* d, std::string_view where,
                         const std::string& path) {
  for (const auto& [key, value] : s.fields()) {
    const std::string at = path.empty() ? key : path + "." + key;
    const pb::FieldDescriptor* f = d->FindFieldByName(key);
    if (f == nullptr) f = d->FindFieldByCamelcaseName(key);
    if (f == nullptr) {
      return InvalidOption(where, at, ValueText(value),
                           "a field of " + d->full_name() + " (" + FieldNames(d) + ")");
    }
    if (value.kind_case() == pb::Value::kNullValue) continue;
    if (f->is_map()) {
      if (value.kind_case() != pb::Value::kStructValue)
        return InvalidOption(where, at, ValueText(value), "an object");
      const pb::FieldDescriptor* vf = f->message_type()->map_value();
      for (const auto& [k, v] : value.struct_value().fields()) {
        if (absl::Status st = CheckValue(vf, v, where, at + "[\"" + k + "\"]"); !st.ok()) return st;
      }
    } else if (f->is_repeated()) {
      if (value.kind_case() != pb::Value::kListValue)
        return InvalidOption(where, at, ValueText(value),
                             std::string("a list (not ") + JsonKind(value) + ")");
      const auto& list = value.list_value().values();
      for (int i = 0; i < list.size(); ++i) {
        if (absl::Status st = CheckValue(f, list[i], where, at + "[" + std::to_string(i) + "]");
            !st.ok())
          return st;
      }
    } else if (absl::Status st = CheckValue(f, value, where, at); !st.ok()) {
      return st;
    }
  }
  return absl::OkStatus();
}

bool Holds(OptionOp op, double lo, double hi, double x) {
  if (!std::isfinite(x)) return false;
  switch (op) {
    case OptionOp::kGt:
      return x > lo;
    case OptionOp::kGe:
      return x >= lo;
    case OptionOp::kLt:
      return x < lo;
    case OptionOp::kLe:
      return x <= lo;
    case OptionOp::kIn:
      return x >= lo && x <= hi;
  }
  return false;
}

double NumberAt(const pb::Message& m, const pb::FieldDescriptor* f, int index) {
  const pb::Reflection* r = m.GetReflection();
  const bool rep = index >= 0;
  switch (f->cpp_type()) {
    case pb::FieldDescriptor::CPPTYPE_INT32:
      return rep ? r->GetRepeatedInt32(m, f, index) : r->GetInt32(m, f);
    case pb::FieldDescriptor::CPPTYPE_INT64:
      return static_cast<double>(rep ? r->GetRepeatedInt64(m, f, index) : r->GetInt64(m, f));
    case pb::FieldDescriptor::CPPTYPE_UINT32:
      return rep ? r->GetRepeatedUInt32(m, f, index) : r->GetUInt32(m, f);
    case pb::FieldDescriptor::CPPTYPE_UINT64:
      return static_cast<double>(rep ? r->GetRepeatedUInt64(m, f, index) : r->GetUInt64(m, f));
    case pb::FieldDescriptor::CPPTYPE_DOUBLE:
      return rep ? r->GetRepeatedDouble(m, f, index) : r->GetDouble(m, f);
    case pb::FieldDescriptor::CPPTYPE_FLOAT:
      return rep ? r->GetRepeatedFloat(m, f, index) : r->GetFloat(m, f);
    case pb::FieldDescriptor::CPPTYPE_ENUM:
      return rep ? r->GetRepeatedEnumValue(m, f, index) : r->GetEnumValue(m, f);
    default:
      return std::numeric_limits<double>::quiet_NaN();
  }
}

}  // namespace

std::string OptionRuleText(std::string_view field, OptionOp op, double lo, double hi) {
  const std::string f(field);
  switch (op) {
    case OptionOp::kGt:
      return f + " > " + Number(lo);
    case OptionOp::kGe:
      return f + " >= " + Number(lo);
    case OptionOp::kLt:
      return f + " < " + Number(lo);
    case OptionOp::kLe:
      return f + " <= " + Number(lo);
    case OptionOp::kIn:
      return Number(lo) + " <= " + f + " <= " + Number(hi);
  }
  return f;
}

absl::Status InvalidOption(std::string_view where, std::string_view field, std::string_view value,
                           std::string_view rule) {
  return absl::InvalidArgumentError(Join(where, field) + " = " + std::string(value) +
                                    ". Violated constraint: " + std::string(rule));
}

absl::Status CheckOptions(const pb::Message& msg, std::string_view where,
                          const OptionTable& table) {
  const pb::Descriptor* d = msg.GetDescriptor();
  for (const OptionRule& rule : table) {
    const pb::FieldDescriptor* f = d->FindFieldByName(std::string(rule.field));
    if (f == nullptr || f->cpp_type() == pb::FieldDescriptor::CPPTYPE_MESSAGE ||
        f->cpp_type() == pb::FieldDescriptor::CPPTYPE_STRING ||
        f->cpp_type() == pb::FieldDescriptor::CPPTYPE_BOOL) {
      return absl::InternalError("option table of " + d->full_name() + ": no numeric field '" +
                                 std::string(rule.field) + "'");
    }
    if (f->is_repeated()) {
      const int n = msg.GetReflection()->FieldSize(msg, f);
      for (int i = 0; i < n; ++i) {
        const double x = NumberAt(msg, f, i);
        if (!Holds(rule.op, rule.lo, rule.hi, x)) {
          return InvalidOption(where, std::string(rule.field) + "[" + std::to_string(i) + "]",
                               Number(x), rule.text);
        }
      }
    } else if (const double x = NumberAt(msg, f, -1); !Holds(rule.op, rule.lo, rule.hi, x)) {
      return InvalidOption(where, rule.field, Number(x), rule.text);
    }
  }
  return absl::OkStatus();
}

absl::Status ParseJsonMessage(std::string_view json, std::string_view where, pb::Message* msg) {
  msg->Clear();
  const std::string text = json.empty() ? std::string("{}") : std::string(json);
  const std::string what = where.empty() ? msg->GetDescriptor()->full_name() : std::string(where);
  pb::Value any;
  if (auto s = pb::util::JsonStringToMessage(text, &any); !s.ok()) {
    return absl::InvalidArgumentError(what + ": not JSON (" + std::string(s.message()) +
                                      "): " + text.substr(0, 80));
  }
  if (any.kind_case() != pb::Value::kStructValue) {
    return InvalidOption(where, "", ValueText(any), "a JSON object");
  }
  if (msg->GetDescriptor() == pb::Struct::descriptor()) {  // any object: a plugin's options
    msg->CopyFrom(any.struct_value());
    return absl::OkStatus();
  }
  if (absl::Status s = CheckStruct(any.struct_value(), msg->GetDescriptor(), where, ""); !s.ok())
    return s;
  pb::util::JsonParseOptions options;
  options.ignore_unknown_fields = false;
  if (auto s = pb::util::JsonStringToMessage(text, msg, options); !s.ok()) {
    return absl::InvalidArgumentError(what + ": " + std::string(s.message()));
  }
  return absl::OkStatus();
}

void MergeOptionsOver(const pb::Message& given, pb::Message* defaults) {
  const pb::Reflection* r = given.GetReflection();
  const pb::Descriptor* d = given.GetDescriptor();
  for (int i = 0; i < d->field_count(); ++i) {
    const pb::FieldDescriptor* f = d->field(i);
    if (f->is_repeated() && r->FieldSize(given, f) > 0)
      defaults->GetReflection()->ClearField(defaults, f);
  }
  defaults->MergeFrom(given);
}

namespace {

// Compact JSON with the keys of every object sorted and integral numbers without a fraction, so
// that equal options print alike (protobuf's printer leaves map order, e.g. a Struct's, open).
void PrintCanonical(const pb::Value& v, std::string& out) {
  switch (v.kind_case()) {
    case pb::Value::kNumberValue: {
      const double x = v.number_value();
      char buf[32];
      if (x == std::floor(x) && std::abs(x) < 1e15) {
        std::snprintf(buf, sizeof buf, "%lld", static_cast<long long>(x));
      } else {
        auto r = std::to_chars(buf, buf + sizeof buf, x);
        *r.ptr = '\0';
      }
      out += buf;
      return;
    }
    case pb::Value::kStringValue: out += ValueText(v); return;
    case pb::Value::kBoolValue: out += v.bool_value() ? "true" : "false"; return;
    case pb::Value::kStructValue: {
      std::vector<const std::string*> keys;
      for (const auto& [k, unused] : v.struct_value().fields()) keys.push_back(&k);
      std::sort(keys.begin(), keys.end(), [](auto* a, auto* b) { return *a < *b; });
      out += '{';
      for (std::size_t i = 0; i < keys.size(); ++i) {
        if (i) out += ',';
        pb::Value key;
        key.set_string_value(*keys[i]);
        out += ValueText(key);
        out += ':';
        PrintCanonical(v.struct_value().fields().at(*keys[i]), out);
      }
      out += '}';
      return;
    }
    case pb::Value::kListValue: {
      out += '[';
      for (int i = 0; i < v.list_value().values_size(); ++i) {
        if (i) out += ',';
        PrintCanonical(v.list_value().values(i), out);
      }
      out += ']';
      return;
    }
    default: out += "null"; return;
  }
}

}  // namespace

std::string MessageToJson(const pb::Message& msg) {
  pb::util::JsonPrintOptions options;
  options.preserve_proto_field_names = true;
  std::string text;
  pb::Value v;
  if (!pb::util::MessageToJsonString(msg, &text, options).ok() ||
      !pb::util::JsonStringToMessage(text, &v).ok())
    return "{}";
  std::string out;
  PrintCanonical(v, out);
  return out;
}

absl::StatusOr<std::optional<std::int64_t>> SamplesFromTime(std::string_view where,
                                                            std::string_view name,
                                                            std::optional<double> seconds,
                                                            std::optional<std::int64_t> samples,
                                                            double sample_rate_hz) {
  const std::string s_key = std::string(name) + "_s";
  const std::string n_key = std::string(name) + "_samples";
  if (seconds && samples) {
    return InvalidOption(where, s_key, Number(*seconds),
                         "exactly one of " + s_key + " and " + n_key + " (" + n_key + " = " +
                             std::to_string(*samples) + " is given too)");
  }
  if (samples) return std::optional<std::int64_t>(*samples);
  if (!seconds) return std::optional<std::int64_t>();
  if (!(sample_rate_hz > 0) || !std::isfinite(sample_rate_hz)) {
    return InvalidOption(where, "sample_rate_hz", Number(sample_rate_hz),
                         "sample_rate_hz > 0 (to convert " + s_key + " to samples)");
  }
  if (!std::isfinite(*seconds) || *seconds < 0 || *seconds * sample_rate_hz > 9e15) {
    return InvalidOption(where, s_key, Number(*seconds), s_key + " >= 0 and finite");
  }
  return std::optional<std::int64_t>(std::llround(*seconds * sample_rate_hz));
}

}  // namespace pmon
