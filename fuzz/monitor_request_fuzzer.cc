// Fuzz target: the Monitor request validator — the checks a MonitorRequest and a Train example
// get at the server's edge before anything of them is used (monitor_stream.cc, monitor_service.cc):
// ValidateBatch (columns, stamps, finite wrenches), CheckStampRate at 500 Hz, then the conversion
// to samples; and ValidateExample against the uci_lp1 header. The bytes are a serialized
// MonitorRequest (what gRPC hands the server); protobuf's parser refuses what is not one.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "pmon/framework/dataset.h"
#include "pmon/framework/sensor_batch.h"
#include "pmon/v1/monitor.pb.h"
#include "proto_convert.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  pmon::v1::MonitorRequest req;
  if (!req.ParseFromArray(data, static_cast<int>(size))) return 0;
  if (req.has_batch()) {
    const pmon::v1::SensorBatch& b = req.batch();
    if (pmon::ValidateBatch(b).ok() && pmon::monitor::CheckStampRate(b, 500.0).ok()) {
      std::vector<pmon::Sample> samples;
      pmon::ToSamples(b, &samples);
      if (samples.size() != static_cast<std::size_t>(b.stamp_ns_size())) __builtin_trap();
    }
    // The same bytes as a Train example of the UCI task (its samples are this batch).
    static const pmon::v1::DatasetHeader header = [] {
      pmon::v1::DatasetHeader h;
      h.set_sample_rate_hz(500.0);
      h.set_task("uci_lp1");
      for (const char* e : {"normal", "collision", "front_collision", "obstruction"}) {
        h.add_event_names(e);
      }
      return h;
    }();
    pmon::v1::EventExample ex;
    ex.set_event(req.state().state().empty() ? "normal" : req.state().state());
    *ex.mutable_samples() = b;
    (void)pmon::ValidateExample(ex, header);
  }
  return 0;
}
