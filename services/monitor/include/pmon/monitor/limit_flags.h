#pragma once
// pmon-monitor's resource flags (limits.h) in one call, so that main.cc gets one line:
//
//   pmon::monitor::MonitorLimits limits;
//   pmon::monitor::AddLimitFlags(app, &limits);
//   CLI11_PARSE(app, argc, argv);
//   config.limits = limits;

#include <string>

#include "CLI/CLI.hpp"
#include "pmon/monitor/limits.h"

namespace pmon::monitor {

inline void AddLimitFlags(CLI::App& app, MonitorLimits* l) {
  app.add_option("--max-train-examples", l->max_train_examples,
                 "Examples one streamed Train call may send; more get RESOURCE_EXHAUSTED")
      ->check(CLI::Range(std::int64_t{1}, std::int64_t{1} << 40))
      ->capture_default_str();
  app.add_option("--max-train-bytes", l->max_train_bytes,
                 "Bytes of examples all streamed Train calls may hold at once; beyond it "
                 "RESOURCE_EXHAUSTED")
      ->check(CLI::Range(std::int64_t{1024}, std::int64_t{1} << 40))
      ->capture_default_str();
  app.add_option("--stream-keep-samples", l->stream_keep_samples,
                 "Samples of buffer a Monitor stream keeps between batches; a larger batch's "
                 "buffers are released after it")
      ->check(CLI::Range(1, 1 << 24))
      ->capture_default_str();
  app.add_option("--max-calls-per-client", l->max_calls_per_client,
                 "Concurrent Train/Recognize/GetModel/PutModel calls of one client connection; "
                 "more get RESOURCE_EXHAUSTED")
      ->check(CLI::Range(1, 1 << 16))
      ->capture_default_str();
  app.add_option("--slice-samples", l->slice_samples,
                 "A Monitor batch of more samples runs off gRPC's threads, on the slice workers, "
                 "this many samples at a time, the streams with large batches taking turns")
      ->check(CLI::Range(1, 1 << 24))
      ->capture_default_str();
  app.add_option("--slice-workers", l->slice_workers,
                 "Threads running the large batches' slices (--slice-samples)")
      ->check(CLI::Range(1, 256))
      ->capture_default_str();
  app.add_option("--slice-nice", l->slice_nice,
                 "Added to the slice workers' nice value, so that on a busy CPU every stream's "
                 "reads, small batches and writes run before the large batches (0: as equals)")
      ->check(CLI::Range(0, 19))
      ->capture_default_str();
}

}  // namespace pmon::monitor
