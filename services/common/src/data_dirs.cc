#include "pmon/service/data_dirs.h"

#include <ext/stdio_filebuf.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <optional>

#include "absl/strings/str_cat.h"

namespace pmon::service {
namespace {

namespace fs = std::filesystem;

// A stream over a descriptor it owns (libstdc++'s stdio_filebuf closes it).
class FdStream final : public std::istream {
 public:
  explicit FdStream(int fd) : std::istream(nullptr), buf_(fd, std::ios::in | std::ios::binary) {
    rdbuf(&buf_);
  }

 private:
  __gnu_cxx::stdio_filebuf<char> buf_;
};

// Components of a path, "." and empty ones dropped; nullopt when one is "..".
std::optional<std::vector<std::string>> Components(const fs::path& p) {
  std::vector<std::string> out;
  for (const fs::path& c : p.relative_path()) {
    const std::string s = c.string();
    if (s.empty() || s == ".") continue;
    if (s == "..") return std::nullopt;
    out.push_back(s);
  }
  return out;
}

// The rest of `name` below `dir` when `name` starts with it.
std::optional<std::vector<std::string>> Below(const std::vector<std::string>& name,
                                              const fs::path& dir) {
  const std::optional<std::vector<std::string>> d = Components(dir);
  if (!d || d->size() > name.size()) return std::nullopt;
  for (std::size_t i = 0; i < d->size(); ++i) {
    if ((*d)[i] != name[i]) return std::nullopt;
  }
  return std::vector<std::string>(name.begin() + static_cast<std::ptrdiff_t>(d->size()), name.end());
}

// Walks `rest` from `dir` without following links; the regular file's descriptor or -1.
int OpenBelow(const fs::path& dir, const std::vector<std::string>& rest) {
  if (rest.empty()) return -1;
  int at = open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  for (std::size_t i = 0; at >= 0 && i + 1 < rest.size(); ++i) {
    const int next = openat(at, rest[i].c_str(), O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
    close(at);
    at = next;
  }
  if (at < 0) return -1;
  const int fd = openat(at, rest.back().c_str(),
                        O_RDONLY | O_NOFOLLOW | O_NONBLOCK | O_NOCTTY | O_CLOEXEC);
  close(at);
  if (fd < 0) return -1;
  struct stat st {};
  if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    close(fd);
    return -1;
  }
  // Regular files never block; reads need not see EAGAIN handling.
  fcntl(fd, F_SETFL, fcntl(fd, F_GETFL) & ~O_NONBLOCK);
  return fd;
}

}  // namespace

void AddDataDirFlags(CLI::App& app, std::vector<fs::path>* dirs) {
  app.add_option("--data-dir", *dirs,
                 "directory of the files a client may name (Train and Calibrate dataset_path): "
                 "only regular files inside it, no symbolic links, no '..'; repeatable (default: "
                 "none, client-named files are refused)");
}

absl::StatusOr<DataDirs> DataDirs::Create(const std::vector<fs::path>& dirs) {
  DataDirs out;
  for (const fs::path& d : dirs) {
    std::error_code ec;
    const fs::path canonical = fs::canonical(d, ec);
    if (ec || !fs::is_directory(canonical, ec)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "--data-dir = ", d.string(), ". Violated constraint: an existing directory"));
    }
    out.dirs_.push_back({fs::absolute(d, ec).lexically_normal(), canonical});
  }
  return out;
}

absl::StatusOr<int> DataDirs::OpenFd(std::string_view field, std::string_view name) const {
  const fs::path p(name);
  const std::optional<std::vector<std::string>> parts = Components(p);
  if (parts && !name.empty()) {
    for (const Dir& d : dirs_) {
      for (const fs::path* base : {&d.configured, &d.canonical}) {
        std::optional<std::vector<std::string>> rest =
            p.is_absolute() ? Below(*parts, *base) : parts;
        if (!rest) continue;
        if (const int fd = OpenBelow(*base, *rest); fd >= 0) return fd;
        if (!p.is_absolute()) break;  // the same walk from the canonical path
      }
    }
  }
  return absl::NotFoundError(absl::StrCat(
      std::string(field), " = '", std::string(name),
      "': no regular file of that name in the data directories (--data-dir)"));
}

absl::StatusOr<std::unique_ptr<std::istream>> DataDirs::Open(std::string_view field,
                                                             std::string_view name) const {
  absl::StatusOr<int> fd = OpenFd(field, name);
  if (!fd.ok()) return fd.status();
  return std::unique_ptr<std::istream>(std::make_unique<FdStream>(*fd));
}

}  // namespace pmon::service
