#include "pmon/framework/uci.h"

#include <cctype>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace pmon {
namespace {

std::string Trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

}  // namespace

absl::StatusOr<std::vector<UciInstance>> ParseUciFile(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) return absl::NotFoundError("cannot open UCI data file " + path.string());
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  std::vector<UciInstance> out;
  std::size_t i = 0;
  const std::string where = path.filename().string();
  while (i < lines.size()) {
    const std::string head = Trim(lines[i]);
    if (head.empty()) {
      ++i;
      continue;
    }
    if (head.find_first_of(" \t") != std::string::npos ||
        !std::isalpha(static_cast<unsigned char>(head[0]))) {
      return absl::InvalidArgumentError(where + " line " + std::to_string(i + 1) +
                                        ": expected a class name, got '" + head + "'");
    }
    UciInstance inst;
    inst.index = static_cast<int>(out.size()) + 1;
    inst.label = head;
    for (int s = 0; s < kUciSamples; ++s) {
      const std::size_t ln = i + 1 + s;
      if (ln >= lines.size()) {
        return absl::InvalidArgumentError(where + ": instance " + std::to_string(inst.index) +
                                          " ('" + head + "') ends after " + std::to_string(s) +
                                          " of 15 samples");
      }
      std::istringstream ls(lines[ln]);
      for (int c = 0; c < kUciChannels; ++c) {
        long long v = 0;
        if (!(ls >> v)) {
          return absl::InvalidArgumentError(
              where + " line " + std::to_string(ln + 1) + ": sample " + std::to_string(s + 1) +
              " of instance " + std::to_string(inst.index) +
              " needs 6 integers Fx Fy Fz Tx Ty Tz, got '" + Trim(lines[ln]) + "'");
        }
        inst.values[s][c] = static_cast<int>(v);
      }
      std::string extra;
      if (ls >> extra) {
        return absl::InvalidArgumentError(where + " line " + std::to_string(ln + 1) +
                                          ": more than 6 values ('" + extra + "')");
      }
    }
    out.push_back(inst);
    i += 1 + kUciSamples;
  }
  if (out.empty()) return absl::InvalidArgumentError(where + ": no instances");
  return out;
}

}  // namespace pmon
