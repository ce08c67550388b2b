#include "pmon/framework/atomic_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <system_error>

#include "pmon/framework/status.h"

namespace pmon {
namespace fs = std::filesystem;
namespace {

// fsync(2) of the file or directory at `p`, opened for that alone. EINTR is retried; anything else
// is UNAVAILABLE naming the step.
absl::Status SyncPath(const fs::path& p, int flags, const char* what) {
  int fd;
  do {
    fd = ::open(p.c_str(), flags | O_CLOEXEC);
  } while (fd < 0 && errno == EINTR);
  if (fd < 0) {
    return absl::UnavailableError(std::string("open ") + what + " " + p.string() +
                                  " to fsync: " + std::strerror(errno));
  }
  int r;
  do {
    r = ::fsync(fd);
  } while (r != 0 && errno == EINTR);
  const int err = errno;
  ::close(fd);
  if (r != 0) {
    return absl::UnavailableError(std::string("fsync ") + what + " " + p.string() + ": " +
                                  std::strerror(err));
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<AtomicFileWriter> AtomicFileWriter::Open(const fs::path& path) {
  AtomicFileWriter w;
  w.path_ = path;
  w.tmp_ = path;
  w.tmp_ += ".tmp";
  w.out_.open(w.tmp_, std::ios::binary | std::ios::trunc);
  if (!w.out_) return absl::UnavailableError("cannot create " + w.tmp_.string());
  return w;
}

AtomicFileWriter::AtomicFileWriter(AtomicFileWriter&& other) noexcept
    : path_(std::move(other.path_)),
      tmp_(std::move(other.tmp_)),
      out_(std::move(other.out_)),
      done_(other.done_) {
  other.done_ = true;
}

AtomicFileWriter::~AtomicFileWriter() {
  if (done_ || tmp_.empty()) return;
  out_.close();
  std::error_code ec;
  fs::remove(tmp_, ec);
}

absl::Status AtomicFileWriter::Commit() {
  if (done_) return absl::FailedPreconditionError(path_.string() + ": already committed");
  out_.flush();
  out_.close();
  if (!out_) return absl::UnavailableError("write failed: " + tmp_.string());
  // The data before the name: a rename that reaches the disk ahead of the blocks it names would
  // leave an empty or partial file under <path> after a power loss (ext4 without auto_da_alloc,
  // XFS). An error here leaves <path> as it was; the destructor removes the temporary.
  PMON_RETURN_IF_ERROR(SyncPath(tmp_, O_WRONLY, "file"));
  std::error_code ec;
  fs::rename(tmp_, path_, ec);
  if (ec) return absl::UnavailableError("rename " + tmp_.string() + ": " + ec.message());
  done_ = true;
  // The name: the rename is an update of the directory, durable once the directory is synced.
  fs::path dir = path_.parent_path();
  if (dir.empty()) dir = ".";
  absl::Status dir_synced = SyncPath(dir, O_RDONLY | O_DIRECTORY, "directory");
  if (!dir_synced.ok()) {
    return absl::UnavailableError(std::string(dir_synced.message()) + " (" + path_.string() +
                                  " is in place but may not survive a power loss)");
  }
  return absl::OkStatus();
}

absl::Status WriteFileAtomically(const fs::path& path, std::string_view bytes) {
  absl::StatusOr<AtomicFileWriter> w = AtomicFileWriter::Open(path);
  if (!w.ok()) return w.status();
  w->stream().write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  return w->Commit();
}

}  // namespace pmon
