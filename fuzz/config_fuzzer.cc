// Fuzz target: configuration files through the typed parsers of framework/engine config.h — the
// server config as JSON (ParseServerConfig: protobuf's JSON mapping, the rule table, the nested
// detector and feature stage at the configured rate) and as YAML (YamlToJson first, as
// ReadConfigText does for .yaml files), and a detector message on its own (ParseOptions +
// DetectorFromMessage at 500 Hz). The first byte picks the path; the rest is the file.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "pmon/framework/config.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::string_view text(reinterpret_cast<const char*>(data) + 1, size - 1);
  switch (data[0] % 3) {
    case 0:
      (void)pmon::ParseServerConfig(text);
      break;
    case 1: {
      auto json = pmon::YamlToJson(text);
      if (json.ok()) (void)pmon::ParseServerConfig(*json);
      break;
    }
    default: {
      auto m = pmon::ParseOptions<pmon::v1::DetectorConfig>(text, "detector");
      if (m.ok()) {
        pmon::DetectorConfig defaults;
        defaults.sample_rate_hz = 500.0;
        (void)pmon::DetectorFromMessage(*m, defaults);
      }
      break;
    }
  }
  return 0;
}
