#pragma once
// The file format of the UCI "Robot Execution Failures" set (Seabra Lopes & Camarinha-Matos, UCI
// Machine Learning Repository 1999, CC BY 4.0, DOI 10.24432/C5M89N): the one reader of its
// lpN.data files. Building datasets from the records (de-duplication, checksums, the header) is
// eval's ImportUci (pmon/eval/uci.h); tests that only need the windows call ParseUciFile.
//
// File format (lp1.data … lp5.data): ASCII; each instance is a line with the class name followed
// by 15 lines of 6 tab-separated integers Fx Fy Fz Tx Ty Tz, instances separated by blank lines.
// The values are the sensor's raw counts: the data gives no units and the records keep them as
// given (NOT the SI convention of signal.h). The 15 samples span 315 ms after the controller
// detected a failure, onset at sample 0.
//
// Thread-safety: a plain function over a file; no shared state.

#include <filesystem>
#include <string>
#include <vector>

#include "absl/status/statusor.h"

namespace pmon {

inline constexpr int kUciSamples = 15;
inline constexpr int kUciChannels = 6;

struct UciInstance {
  int index = 0;  // 1-based position in the file, as the data README counts
  std::string label;
  int values[kUciSamples][kUciChannels] = {};  // [sample][Fx Fy Fz Tx Ty Tz], raw counts
};

// Parses one lpN.data file into its instances, in file order. A file that cannot be opened is
// NOT_FOUND; a malformed one is INVALID_ARGUMENT naming the file, the line and what was expected
// there (a class name; 6 integers per sample; 15 samples per instance; at least one instance).
absl::StatusOr<std::vector<UciInstance>> ParseUciFile(const std::filesystem::path& path);

}  // namespace pmon
