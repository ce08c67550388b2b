#pragma once
// absl::Status ⇄ grpc::Status at a service edge — the one mapping every pmon server and client
// uses. The canonical codes are the same numbers on both sides (checked at compile time), so the
// code passes through unchanged and the message is kept; nothing is lost or reinterpreted.
//
//   return service::ToGrpcStatus(host.Unload(name));                  // server handler
//   PMON_RETURN_IF_ERROR(service::FromGrpcStatus(stub->Call(...), "Monitor stream"));  // client

#include <grpcpp/support/status.h>

#include <string_view>

#include "absl/status/status.h"

namespace pmon::service {

grpc::Status ToGrpcStatus(const absl::Status& status);

// `context` (e.g. the call's name), when given, prefixes the message as "context: message".
absl::Status FromGrpcStatus(const grpc::Status& status, std::string_view context = {});

}  // namespace pmon::service
