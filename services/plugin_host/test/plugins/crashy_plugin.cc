// The isolation tests' plugin, built twice: "crashy" and "steady" (PMON_TEST_PLUGIN_NAME). It
// behaves (a tiny trained model: the mean fx of the training windows) until told to fault
// (crashy_options.proto): a segfault, an abort, a bus error, a hang, a throw, a runaway
// allocation, or an attempt to open a file or start a process, in Recognize when
// a window holds a sample with fz above trigger_fz, or in Train; or an attempt to connect a socket.
//
// Model bytes: "crashy-model 1 <mean fx>". Scores of admissible event i: −|mean fx of the window
// − mean fx of the model − i|, so answers depend on the input and the model, and an untrained
// instance is visible (kNotTrained). Both builds register pmon.crashy.v1.CrashyOptions with
// protobuf: they can share a server only out of process.
#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/mman.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cerrno>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "crashy_options.pb.h"
#include "pmon/framework/options.h"
#include "pmon/framework/plugin_export.h"
#include "pmon/framework/status.h"

namespace {

using Fault = pmon::crashy::v1::CrashyOptions::Fault;
constexpr std::string_view kMagic = "crashy-model 1 ";

[[noreturn]] void BusError() {
  // A memory file, not a named one: the host's syscall filter forbids opening files by name.
  const int fd = memfd_create("pmon_crashy_bus", 0);
  if (fd < 0 || ftruncate(fd, 4096) != 0) std::abort();
  auto* p = static_cast<volatile char*>(mmap(nullptr, 4096, PROT_READ, MAP_SHARED, fd, 0));
  if (p == MAP_FAILED || ftruncate(fd, 0) != 0) std::abort();
  (void)p[0];  // the page is past the end of the file now: SIGBUS
  std::abort();
}

// What a plugin could do to reach past its process; the outcome is thrown, so the caller sees
// it in the fault: "open /proc/self/status: opened" or "...: Operation not permitted".
[[noreturn]] void OpenByName() {
  const int fd = open("/proc/self/status", O_RDONLY | O_CLOEXEC);
  const std::string what = fd >= 0 ? "opened" : std::strerror(errno);
  if (fd >= 0) close(fd);
  throw std::runtime_error("open /proc/self/status: " + what);
}

[[noreturn]] void Spawn() {
  const pid_t pid = fork();
  if (pid == 0) _exit(0);
  const std::string what = pid > 0 ? "started" : std::strerror(errno);
  if (pid > 0) waitpid(pid, nullptr, 0);
  throw std::runtime_error("fork: " + what);
}

// "socket: Operation not permitted" (the filter), "connect 127.0.0.1:P: Network is unreachable"
// (a network namespace of its own: its loopback is down), or "connected".
[[noreturn]] void Connect(int port) {
  const int fd = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) throw std::runtime_error(std::string("socket: ") + std::strerror(errno));
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  const int rc = connect(fd, reinterpret_cast<const sockaddr*>(&a), sizeof a);
  const std::string what = rc == 0 ? "connected" : std::strerror(errno);
  close(fd);
  throw std::runtime_error("connect 127.0.0.1:" + std::to_string(port) + ": " + what);
}

// 64 MiB blocks, each written, up to 4 GiB: under the host's memory limit the allocation throws
// std::bad_alloc part way (and the blocks held so far are freed as it unwinds).
void Allocate() {
  constexpr std::size_t kBlock = std::size_t{64} << 20;
  std::vector<std::unique_ptr<char[]>> held;
  for (int i = 0; i < 64; ++i) {
    held.push_back(std::make_unique<char[]>(kBlock));
    std::memset(held.back().get(), 1, kBlock);
  }
}

void Act(Fault f, int port) {
  switch (f) {
    case pmon::crashy::v1::CrashyOptions::SEGV:
      *reinterpret_cast<volatile int*>(std::uintptr_t{16}) = 1;
      std::abort();
    case pmon::crashy::v1::CrashyOptions::ABORT:
      std::abort();
    case pmon::crashy::v1::CrashyOptions::BUS:
      BusError();
    case pmon::crashy::v1::CrashyOptions::HANG:
      for (;;) std::this_thread::sleep_for(std::chrono::hours(1));
    case pmon::crashy::v1::CrashyOptions::THROW:
      throw std::runtime_error("crashy was told to throw");
    case pmon::crashy::v1::CrashyOptions::ALLOC:
      Allocate();
      return;
    case pmon::crashy::v1::CrashyOptions::OPEN:
      OpenByName();
    case pmon::crashy::v1::CrashyOptions::SPAWN:
      Spawn();
    case pmon::crashy::v1::CrashyOptions::CONNECT:
      Connect(port);
    default:
      return;
  }
}

double MeanFx(const pmon::EventWindow& w) {
  double s = 0;
  for (const auto& x : w.samples) s += x.wrench[pmon::kFx];
  return w.samples.empty() ? 0.0 : s / static_cast<double>(w.samples.size());
}

class Crashy final : public pmon::MonitorPlugin {
 public:
  pmon::PluginInfo Info() const override {
    return {PMON_TEST_PLUGIN_NAME, "1.0.0", "faults on demand (isolation test plugin)",
            pmon::kNeedsWrench, true};
  }

  absl::Status Configure(std::string_view json, const pmon::TaskModel&) override {
    PMON_ASSIGN_OR_RETURN(options_, pmon::ParseOptions<pmon::crashy::v1::CrashyOptions>(
                                        json, PMON_TEST_PLUGIN_NAME));
    trained_ = false;
    return absl::OkStatus();
  }

  absl::StatusOr<pmon::TrainReport> Train(const pmon::TrainingSet& set) override {
    Act(options_.train_fault(), options_.connect_port());
    double s = 0;
    for (const auto& ex : set.examples) s += MeanFx(ex.window);
    mean_ = set.examples.empty() ? 0.0 : s / static_cast<double>(set.examples.size());
    trained_ = true;
    pmon::TrainReport r;
    r.summary = "mean fx " + std::to_string(mean_);
    r.models.push_back({"", static_cast<int>(set.examples.size()), 1, mean_, {mean_}, true});
    return r;
  }

  bool trained() const override { return trained_; }

  pmon::RecognizeCode Recognize(const pmon::EventWindow& w, std::span<const int> admissible,
                                pmon::Recognition& out) const override {
    for (const auto& x : w.samples) {
      if (x.wrench[pmon::kFz] > options_.trigger_fz()) {
        Act(options_.recognize_fault(), options_.connect_port());
        break;
      }
    }
    if (out.log_scores.size() < admissible.size()) return pmon::RecognizeCode::kBadInput;
    const double m = MeanFx(w) - mean_;
    for (std::size_t i = 0; i < admissible.size(); ++i) {
      out.log_scores[i] = -std::abs(m - static_cast<double>(i));
    }
    out.best = pmon::ArgmaxConfidence(out.log_scores.first(admissible.size()), &out.confidence);
    return pmon::RecognizeCode::kOk;
  }

  absl::StatusOr<std::string> SaveModel() const override {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.17g", mean_);
    return std::string(kMagic) + buf;
  }

  absl::Status LoadModel(std::string_view bytes) override {
    if (!bytes.starts_with(kMagic)) {
      return absl::InvalidArgumentError(std::string(PMON_TEST_PLUGIN_NAME) +
                                        " model: bad magic");
    }
    mean_ = std::strtod(std::string(bytes.substr(kMagic.size())).c_str(), nullptr);
    trained_ = true;
    return absl::OkStatus();
  }

 private:
  pmon::crashy::v1::CrashyOptions options_;
  double mean_ = 0;
  bool trained_ = false;
};

std::unique_ptr<pmon::MonitorPlugin> Create() { return std::make_unique<Crashy>(); }

}  // namespace

PMON_EXPORT_MONITOR(Create)
