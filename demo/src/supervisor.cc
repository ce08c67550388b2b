#include "pmon/demo/supervisor.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <thread>

#include "absl/strings/str_cat.h"
#include "pmon/service/serve.h"

namespace pmon::demo {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

// How often Start looks for the listening line and for an early exit.
constexpr int kPollMs = 100;
constexpr int kStopPollMs = 100;

// Children to kill: a fixed table so the signal handler only reads plain ints.
volatile sig_atomic_t g_children[kMaxChildren] = {0};

extern "C" void OnStopSignal(int sig) {
  for (int i = 0; i < kMaxChildren; ++i) {
    if (g_children[i] > 0) kill(static_cast<pid_t>(g_children[i]), SIGKILL);
  }
  _exit(128 + sig);
}

}  // namespace

void InstallStopHandler() {
  struct sigaction sa {};
  sa.sa_handler = OnStopSignal;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

absl::Status ChildProcess::Start(const std::vector<std::string>& argv, const fs::path& log,
                                 double timeout_s) {
  if (pid_ > 0) return absl::FailedPreconditionError(absl::StrCat(name_, " is running already"));
  if (argv.empty()) return absl::InvalidArgumentError("argv: empty");
  name_ = fs::path(argv[0]).filename().string();
  log_ = log;
  address_.clear();
  ended_.clear();
  for (int i = 0; i < kMaxChildren && slot_ < 0; ++i) {
    if (g_children[i] == 0) slot_ = i;
  }
  if (slot_ < 0) {
    return absl::ResourceExhaustedError(
        absl::StrCat(name_, ": ", kMaxChildren, " children run already"));
  }
  int out[2];
  if (pipe(out) != 0) return absl::InternalError(absl::StrCat("pipe: ", std::strerror(errno)));
  const int err = open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  const pid_t parent = getpid();
  pid_ = fork();
  if (pid_ < 0) {
    close(out[0]), close(out[1]);
    if (err >= 0) close(err);
    return absl::InternalError(absl::StrCat("fork: ", std::strerror(errno)));
  }
  if (pid_ == 0) {
    prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (getppid() != parent) _exit(127);
    dup2(out[1], STDOUT_FILENO);
    if (err >= 0) dup2(err, STDERR_FILENO);
    close(out[0]);
    std::vector<char*> args;
    for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    execv(args[0], args.data());
    _exit(127);
  }
  if (err >= 0) close(err);
  close(out[1]);
  g_children[slot_] = pid_;
  fd_ = out[0];

  std::string buf;
  const auto until = Clock::now() + std::chrono::milliseconds(static_cast<int>(timeout_s * 1e3));
  while (Clock::now() < until) {
    pollfd p{fd_, POLLIN, 0};
    if (poll(&p, 1, kPollMs) > 0) {
      char c[256];
      const ssize_t n = read(fd_, c, sizeof c);
      if (n > 0) buf.append(c, static_cast<std::size_t>(n));
      // Complete lines only; other output before the listening line is skipped.
      for (auto nl = buf.find('\n'); nl != std::string::npos; nl = buf.find('\n')) {
        auto address = service::ParseListening(std::string_view(buf).substr(0, nl));
        buf.erase(0, nl + 1);
        if (address.ok()) {
          address_ = *address;
          return absl::OkStatus();
        }
        if (!absl::IsNotFound(address.status())) {
          Stop();
          return absl::InvalidArgumentError(absl::StrCat(name_, ": ", address.status().message()));
        }
      }
      if (n <= 0) {  // stdout closed: wait for the exit below
        std::this_thread::sleep_for(std::chrono::milliseconds(kPollMs));
      }
    }
    if (auto st = CheckAlive(); !st.ok()) {
      return absl::UnavailableError(
          absl::StrCat(name_, " ", ended_, " before serving (see ", log_.string(), ")"));
    }
  }
  Stop();
  return absl::DeadlineExceededError(absl::StrCat(name_, " printed no 'listening on' line within ",
                                                  timeout_s, " s (see ", log_.string(), ")"));
}

absl::Status ChildProcess::Ended(int wait_status) {
  pid_ = -1;
  if (slot_ >= 0) g_children[slot_] = 0;
  slot_ = -1;
  if (WIFEXITED(wait_status)) {
    ended_ = absl::StrCat("exited with code ", WEXITSTATUS(wait_status));
  } else if (WIFSIGNALED(wait_status)) {
    ended_ = absl::StrCat("was killed by signal ", WTERMSIG(wait_status), " (",
                          strsignal(WTERMSIG(wait_status)), ")");
  } else {
    ended_ = "ended";
  }
  return absl::UnavailableError(absl::StrCat(name_, " ", ended_, " (see ", log_.string(), ")"));
}

absl::Status ChildProcess::CheckAlive() {
  if (pid_ <= 0) {
    if (!ended_.empty()) {
      return absl::UnavailableError(absl::StrCat(name_, " ", ended_, " (see ", log_.string(), ")"));
    }
    return absl::FailedPreconditionError("the child was never started");
  }
  int status = 0;
  if (waitpid(pid_, &status, WNOHANG) == pid_) return Ended(status);
  return absl::OkStatus();
}

void ChildProcess::Stop() {
  if (pid_ > 0) {
    kill(pid_, SIGTERM);
    int status = 0;
    bool reaped = false;
    const int polls = static_cast<int>(kStopGraceS * 1e3 / kStopPollMs);
    for (int i = 0; i < polls && !reaped; ++i) {
      if (waitpid(pid_, &status, WNOHANG) == pid_) {
        reaped = true;
      } else {
        std::this_thread::sleep_for(std::chrono::milliseconds(kStopPollMs));
      }
    }
    if (!reaped) {
      kill(pid_, SIGKILL);
      waitpid(pid_, &status, 0);
    }
    Ended(status).IgnoreError();
    ended_ = "was stopped";
  }
  if (slot_ >= 0) g_children[slot_] = 0;
  slot_ = -1;
  if (fd_ >= 0) close(fd_);
  fd_ = -1;
}

}  // namespace pmon::demo
