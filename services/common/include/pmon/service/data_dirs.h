#pragma once
// The files a client may name (Train's and Calibrate's dataset_path; docs/security.md): only
// regular files inside the directories the operator configured with --data-dir, like plugins
// come only from --plugin-dir.
//
// Rules. A relative name is looked up in each data directory in turn; an absolute one must start
// with a data directory (as configured, or its canonical path). The rest of the name is walked one
// component at a time from that directory with openat(O_NOFOLLOW): a ".." component, a symbolic
// link anywhere below the data directory, and anything but a regular file are refused. The file
// is opened with O_NONBLOCK, so a FIFO or a device never blocks the calling thread (it is refused
// after fstat). A forbidden name, a missing one and one the server may not read get the same
// answer — NOT_FOUND "<field> = '<name>': no regular file of that name in the data directories
// (--data-dir)" — so a client learns nothing about files outside them. With no data directory
// configured every name gets it.
//
// Not covered: hard links inside a data directory (the operator's to keep out), and a data
// directory being replaced while a file is opened (the directories are opened by path each time).
//
//   PMON_ASSIGN_OR_RETURN(auto dirs, service::DataDirs::Create({"/srv/pmon/data"}));
//   PMON_ASSIGN_OR_RETURN(auto in, dirs.Open("TrainStart.dataset_path", "lp1/train.pmds"));
//   ReadDataset(*in, "lp1/train.pmds");
//
// Threading: immutable after Create; Open may be called from any thread. Each Open holds at most
// one directory descriptor per path component while it walks.

#include <filesystem>
#include <istream>
#include <memory>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"

namespace CLI {
class App;
}

namespace pmon::service {

// Adds --data-dir DIR (repeatable) to a CLI11 app.
void AddDataDirFlags(CLI::App& app, std::vector<std::filesystem::path>* dirs);

class DataDirs {
 public:
  DataDirs() = default;  // no directory: every name is refused
  // INVALID_ARGUMENT naming --data-dir and the value for one that is not an existing directory.
  static absl::StatusOr<DataDirs> Create(const std::vector<std::filesystem::path>& dirs);

  // The opened file as a stream that owns its descriptor (read from the start). `field` names
  // the request field in the one error (NOT_FOUND, above).
  absl::StatusOr<std::unique_ptr<std::istream>> Open(std::string_view field,
                                                     std::string_view name) const;
  // The descriptor itself (the caller closes it), for readers that want one.
  absl::StatusOr<int> OpenFd(std::string_view field, std::string_view name) const;

  bool empty() const { return dirs_.empty(); }

 private:
  struct Dir {
    std::filesystem::path configured, canonical;  // both absolute and lexically normal
  };
  std::vector<Dir> dirs_;
};

}  // namespace pmon::service
