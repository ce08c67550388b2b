#pragma once
// The monitor server's resource limits beyond ServerConfig's max_streams, max_message_bytes and
// max_queued_responses: what one client can make the server hold. Each is a pmon-monitor flag
// (limit_flags.h) and each refusal is RESOURCE_EXHAUSTED naming the limit and its flag
// (docs/bad-input.md; docs/monitor.md "Limits").
//
//   max_train_examples     examples one streamed Train call may send
//   max_train_bytes        bytes of examples held by all streamed Train calls at once (a total
//                          budget: two clients share it)
//   stream_keep_samples    a Monitor stream keeps buffers for this many samples between batches;
//                          a larger batch's buffers are released once it is processed, so an idle
//                          stream holds little whatever it sent before
//   max_calls_per_client   concurrent Train, Recognize, GetModel and PutModel calls of one client
//                          (one connection, service/limits.h)
//
// Fair scheduling (src/slice_scheduler.h): a Monitor batch of at most slice_samples samples runs on
// the gRPC thread that delivered it; a larger one runs on one of slice_workers threads, in slices
// of slice_samples samples, the streams with large batches taking turns — so one client's huge
// batches cannot hold back another's verdicts by more than the CPU they share.
//
//   slice_samples          the largest batch run on the gRPC thread, and the slice of a larger one
//   slice_workers          threads running the large batches' slices
//   slice_nice             added to those threads' nice value (Linux, per thread): on a saturated
//                          CPU the gRPC threads (reads, small batches, writes) run first
//
// Sizing: a 500 Hz stream sends ~100 bytes per sample on the wire (13 doubles and a stamp at most),
// 50 kB/s; the default max_message_bytes (4 MiB) is ~80 s of it per message, far beyond any batch
// a live stream sends, while a 10^6-sample batch (~100 MB) is refused by gRPC before it is read.

#include <cstdint>

namespace pmon::monitor {

struct MonitorLimits {
  std::int64_t max_train_examples = 20000;
  std::int64_t max_train_bytes = std::int64_t{256} << 20;
  int stream_keep_samples = 4096;  // 8 s at 500 Hz
  int max_calls_per_client = 16;
  int slice_samples = 1024;  // ~2 s at 500 Hz; measured, docs/monitor.md "Fair scheduling"
  int slice_workers = 1;
  int slice_nice = 10;
};

}  // namespace pmon::monitor
