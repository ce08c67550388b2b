#pragma once
// Files that appear whole or not at all: write "<path>.tmp", flush, close, rename onto <path>
// (atomic on POSIX within one file system), so a reader never sees a partial file under the final
// name and a failed write leaves the previous file as it was. The one home of this idea: the
// model store of the monitor server, dataset files and the HMM's JSON models use it.
//
// Errors: every failure (cannot create the temporary, a short write, the rename) is UNAVAILABLE —
// the storage refused now, the previous file is intact and a retry may succeed — with a message
// naming the path and the step. Not promised: durability across power loss (no fsync).
//
// Threading: an AtomicFileWriter is one writer's; two writers of one path race on the temporary.
//
//   PMON_RETURN_IF_ERROR(WriteFileAtomically(dir / "hmm.pmodel", blob));
//
//   PMON_ASSIGN_OR_RETURN(AtomicFileWriter w, AtomicFileWriter::Open(path));
//   w.stream() << header;  …
//   PMON_RETURN_IF_ERROR(w.Commit());  // without Commit the temporary is removed

#include <filesystem>
#include <fstream>
#include <string_view>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace pmon {

class AtomicFileWriter {
 public:
  // Creates (truncates) "<path>.tmp" for binary writing.
  static absl::StatusOr<AtomicFileWriter> Open(const std::filesystem::path& path);
  AtomicFileWriter(AtomicFileWriter&& other) noexcept;  // `other` is left committed (inert)
  AtomicFileWriter& operator=(AtomicFileWriter&&) = delete;
  ~AtomicFileWriter();  // uncommitted: the temporary is removed, <path> untouched

  std::ostream& stream() { return out_; }
  const std::filesystem::path& path() const { return path_; }
  const std::filesystem::path& temporary() const { return tmp_; }
  // Flushes, closes and renames the temporary onto the path. Once only.
  absl::Status Commit();

 private:
  AtomicFileWriter() = default;
  std::filesystem::path path_, tmp_;
  std::ofstream out_;
  bool done_ = false;
};

// The whole of `bytes` as <path>, through AtomicFileWriter.
absl::Status WriteFileAtomically(const std::filesystem::path& path, std::string_view bytes);

}  // namespace pmon
