#include "pmon/framework/atomic_file.h"

#include <system_error>

namespace pmon {
namespace fs = std::filesystem;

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
  std::error_code ec;
  fs::rename(tmp_, path_, ec);
  if (ec) return absl::UnavailableError("rename " + tmp_.string() + ": " + ec.message());
  done_ = true;
  return absl::OkStatus();
}

absl::Status WriteFileAtomically(const fs::path& path, std::string_view bytes) {
  absl::StatusOr<AtomicFileWriter> w = AtomicFileWriter::Open(path);
  if (!w.ok()) return w.status();
  w->stream().write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  return w->Commit();
}

}  // namespace pmon
