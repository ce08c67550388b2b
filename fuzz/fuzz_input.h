#pragma once
// Helpers shared by the fuzz targets in this folder (libFuzzer; see fuzz/CMakeLists.txt and
// scripts/fuzz.sh).
//
// Some parsers take a path, not bytes (datasets, UCI files, CSV logs). FileFromBytes puts the
// fuzzer's input in an anonymous in-memory file (memfd_create) and names it through
// /proc/self/fd, so the real file-reading code runs without touching the disk. The object owns the
// descriptor and closes it when it goes; it is not thread-safe (libFuzzer calls one input at a
// time).
//
//   pmon::fuzz::FileFromBytes file(data, size);
//   auto parsed = pmon::ParseUciFile(file.path());

#include <sys/mman.h>
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <string>

namespace pmon::fuzz {

class FileFromBytes {
 public:
  FileFromBytes(const std::uint8_t* data, std::size_t size) {
    fd_ = memfd_create("pmon-fuzz", 0);
    if (fd_ < 0) std::abort();  // the environment, not the input: stop the run loudly
    std::size_t done = 0;
    while (done < size) {
      ssize_t n = write(fd_, data + done, size - done);
      if (n <= 0) std::abort();
      done += static_cast<std::size_t>(n);
    }
    path_ = "/proc/self/fd/" + std::to_string(fd_);
  }
  ~FileFromBytes() { close(fd_); }
  FileFromBytes(const FileFromBytes&) = delete;
  FileFromBytes& operator=(const FileFromBytes&) = delete;

  const std::filesystem::path& path() const { return path_; }

 private:
  int fd_ = -1;
  std::filesystem::path path_;
};

}  // namespace pmon::fuzz
