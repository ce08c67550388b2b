#pragma once
// Errors are values: absl::Status / absl::StatusOr with the canonical codes, which map one to one
// onto gRPC status codes at the service edge. These helpers build the messages pmon uses
// everywhere, in the Ceres style: "<what>.<field> = <value>. Violated constraint: <constraint>".

#include <sstream>
#include <string>
#include <string_view>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace pmon {

template <typename V>
absl::Status InvalidField(std::string_view field, const V& value, std::string_view constraint) {
  std::ostringstream os;
  os << field << " = " << value << ". Violated constraint: " << constraint;
  return absl::InvalidArgumentError(os.str());
}

// Returns early from the enclosing function if `expr` is not OK.
#define PMON_RETURN_IF_ERROR(expr)                \
  do {                                            \
    if (absl::Status _st = (expr); !_st.ok()) {   \
      return _st;                                 \
    }                                             \
  } while (0)

#define PMON_CONCAT_INNER(a, b) a##b
#define PMON_CONCAT(a, b) PMON_CONCAT_INNER(a, b)
#define PMON_ASSIGN_OR_RETURN_IMPL(tmp, lhs, expr) \
  auto tmp = (expr);                               \
  if (!tmp.ok()) return tmp.status();              \
  lhs = std::move(*tmp)
// PMON_ASSIGN_OR_RETURN(auto x, MaybeX());
#define PMON_ASSIGN_OR_RETURN(lhs, expr) \
  PMON_ASSIGN_OR_RETURN_IMPL(PMON_CONCAT(_statusor_, __LINE__), lhs, expr)

}  // namespace pmon
