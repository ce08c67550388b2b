#pragma once
// Typed options: JSON text → a protobuf message, checked against the message's descriptor and one
// table of range rules. The host uses it for its own configuration (proto/pmon/v1/config.proto) and
// every plugin for its options message.
//
// Parsing (ParseJsonMessage, ParseOptions). The text is read with protobuf's own JSON mapping and
// checked strictly against the message's descriptor before it is accepted: an unknown key, a value
// of the wrong JSON type (a string "3" for a number, which protobuf's mapping would take, a
// fractional or out-of-range integer, an enum name that does not exist) is INVALID_ARGUMENT naming
// the field's path, the value and the rule, e.g.
//   hmm.covariance = "ful". Violated constraint: one of full, diagonal, shrinkage, floor
//   detector.delta_ff = 1. Violated constraint: a field of pmon.v1.DetectorConfig (sample_rate_hz
//   …)
// "" means "{}". google.protobuf.Struct / Value fields take any JSON (a plugin's own options), and
// so does a google.protobuf.Struct parsed itself (any JSON object; anything else is rejected).
//
// Rules (OptionRule, CheckOptions). One table per message, one row per rule, in the Ceres
// OPTION_GT habit — the check and its message are one line:
//   const pmon::OptionTable kRules = {
//       PMON_OPTION_GT(delta_f, 0),
//       PMON_OPTION_IN(states, 1, 16),
//   };
// A row reads its field by name through reflection (numbers and enums; a repeated field: every
// element), so a row cannot drift from the message; a row naming a field the message lacks is
// INTERNAL (a programming error, caught by the first test that parses the message). Bounds imply
// finite (NaN and ±inf violate every row). A violation reads
//   <where>.<field> = <value>. Violated constraint: <field> > 0
// Rules across fields are written as code after the table, with InvalidOption for the message.
//
// Times in seconds or samples. SamplesFromTime is the one conversion: exactly one of `<name>_s`
// and `<name>_samples` (or none: the default), seconds rounded to the nearest sample at the
// stream's rate.
//
// Plugin options on the wire: google.protobuf.Struct, not Any. A plugin is a shared library loaded
// at run time: its options message exists only inside it. An Any would need the options' type
// (descriptor) in the server's pool and in every client's before it could even be encoded or
// printed, which ties a Python or Node client to each plugin's .proto and the host to types it
// cannot know before the plugin is loaded. A Struct is schema-less JSON on the wire: any client
// sends it, the host passes it on as JSON text (the plugin boundary stays a string), and the plugin
// validates it against its own descriptor here — so unknown keys and wrong types are still
// rejected with the field's path, by the one party that knows the schema.
//
// A plugin that links generated protobuf code registers its descriptors in the process-wide pool
// when it is loaded; plugins are therefore linked -z nodelete (cmake/pmonPlugin.cmake): the pool
// must never point into an unmapped library, and a second load must not register them again.
//
// Threading: every function here is re-entrant. Allocation: parsing allocates (configuration
// time only, never on the hot path).
//
// Example (a plugin's Configure):
//   PMON_ASSIGN_OR_RETURN(knn::v1::KnnOptions o,
//                         pmon::ParseOptions<knn::v1::KnnOptions>(json, "knn", kKnnRules));

#include <cstdint>
#include <initializer_list>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "google/protobuf/message.h"

namespace pmon {

enum class OptionOp { kGt, kGe, kLt, kLe, kIn };

// One rule on one numeric (or enum) field. `text` is the rule as printed; the macros build it.
struct OptionRule {
  std::string_view field;
  OptionOp op;
  double lo;
  double hi;  // kIn only
  std::string text;
};

using OptionTable = std::vector<OptionRule>;

std::string OptionRuleText(std::string_view field, OptionOp op, double lo, double hi);

#define PMON_OPTION_RULE_(field, op, lo, hi)                                                       \
  ::pmon::OptionRule {                                                                             \
#field, op, double(lo), double(hi), ::pmon::OptionRuleText(#field, op, double(lo), double(hi)) \
  }
#define PMON_OPTION_GT(field, bound) PMON_OPTION_RULE_(field, ::pmon::OptionOp::kGt, bound, 0)
#define PMON_OPTION_GE(field, bound) PMON_OPTION_RULE_(field, ::pmon::OptionOp::kGe, bound, 0)
#define PMON_OPTION_LT(field, bound) PMON_OPTION_RULE_(field, ::pmon::OptionOp::kLt, bound, 0)
#define PMON_OPTION_LE(field, bound) PMON_OPTION_RULE_(field, ::pmon::OptionOp::kLe, bound, 0)
// lo <= field <= hi
#define PMON_OPTION_IN(field, lo, hi) PMON_OPTION_RULE_(field, ::pmon::OptionOp::kIn, lo, hi)

// "<where>.<field> = <value>. Violated constraint: <rule>" as INVALID_ARGUMENT (where may be "").
absl::Status InvalidOption(std::string_view where, std::string_view field, std::string_view value,
                           std::string_view rule);

// Checks every row of `table` against `msg` (the values it holds, defaults where unset); the first
// violation is returned.
absl::Status CheckOptions(const google::protobuf::Message& msg, std::string_view where,
                          const OptionTable& table);

// JSON text into `msg` (cleared first), checked strictly against its descriptor (see the top).
absl::Status ParseJsonMessage(std::string_view json, std::string_view where,
                              google::protobuf::Message* msg);

// A message as compact JSON: field names as in the .proto, unset fields not printed, the keys of
// every object sorted (maps and Structs too) and integral numbers without a fraction, so equal
// options print alike.
std::string MessageToJson(const google::protobuf::Message& msg);

// ParseJsonMessage + CheckOptions.
template <typename Msg>
absl::StatusOr<Msg> ParseOptions(std::string_view json, std::string_view where,
                                 const OptionTable& table = {}) {
  Msg msg;
  if (absl::Status s = ParseJsonMessage(json, where, &msg); !s.ok()) return s;
  if (absl::Status s = CheckOptions(msg, where, table); !s.ok()) return s;
  return msg;
}

// `given` over `defaults`: every field set in `given` replaces the default's (a non-empty repeated
// field replaces the whole list, it is not appended to). Both must be the same message type.
void MergeOptionsOver(const google::protobuf::Message& given, google::protobuf::Message* defaults);

// Options whose defaults live in the plugin's own struct: JSON parsed strictly, laid over
// `defaults` (the struct's values as a message), then `table` checked on the result, so a rule
// also holds for the defaults.
//   PMON_ASSIGN_OR_RETURN(Options o, ParseOptionsOver<Options>(json, "energy", ToOptions({}),
//   kRules));
template <typename Msg>
absl::StatusOr<Msg> ParseOptionsOver(std::string_view json, std::string_view where, Msg defaults,
                                     const OptionTable& table) {
  Msg given;
  if (absl::Status s = ParseJsonMessage(json, where, &given); !s.ok()) return s;
  MergeOptionsOver(given, &defaults);
  if (absl::Status s = CheckOptions(defaults, where, table); !s.ok()) return s;
  return defaults;
}

// A time the user gave in seconds or in samples (config.proto "Times"): the samples, rounded to the
// nearest at `sample_rate_hz`, or nullopt when neither is given. Both given, a non-finite or
// negative time, or a rate <= 0 are INVALID_ARGUMENT naming `<where>.<name>_s`/`_samples`.
absl::StatusOr<std::optional<std::int64_t>> SamplesFromTime(std::string_view where,
                                                            std::string_view name,
                                                            std::optional<double> seconds,
                                                            std::optional<std::int64_t> samples,
                                                            double sample_rate_hz);

}  // namespace pmon
