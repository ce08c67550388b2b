#pragma once
// Files that appear whole or not at all, across a crash and a power loss: write "<path>.tmp",
// flush, close, fsync it, rename it onto <path> (atomic on POSIX within one file system), fsync
// the directory. A reader never sees a partial file under the final name and a failed write leaves
// the previous file as it was. The one home of this idea: the model store of the monitor server,
// dataset files and the HMM's JSON models use it.
//
// Promised, once Commit returns OK: <path> holds the new bytes, and both the bytes and the name
// are on stable storage (fsync of the file, then of its directory), so a power loss afterwards
// keeps the new file. A crash or power loss at any earlier point leaves <path> either the old file
// (or absent, if there was none) or the whole new one — never a mix, never a truncated file.
// Not promised: (1) durability on storage that acknowledges a flush it has not done (a volatile
// write cache without barriers, some virtual disks) or on network file systems with weaker
// rename/fsync semantics; (2) the directories above <path>'s own — a directory created just
// before is durable only once its parent is synced, which this writer does not do; (3) cleanup
// after a crash: a stale "<path>.tmp" may remain (the next write of <path> truncates it);
// (4) which file <path> holds after Commit fails at the directory fsync (the rename has happened;
// the message says so) — only that it is one whole file.
//
// Errors: every failure (cannot create the temporary, a short write, an fsync, the rename) is
// UNAVAILABLE — the storage refused now, the previous file is intact (but see (4)) and a retry may
// succeed — with a message naming the path and the step.
//
// Threading: an AtomicFileWriter is one writer's; two writers of one path race on the temporary.
// Cost: two fsyncs per Commit (milliseconds on a disk, far more on a busy one): for files written
// now and then (models, datasets), not for a hot path.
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
  // Flushes, closes, fsyncs and renames the temporary onto the path, then fsyncs its directory.
  // Once only.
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
