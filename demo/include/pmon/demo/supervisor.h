#pragma once
// Process supervision for the demo: pmon-scorbot, pmon-monitor and pmon-dec run as child
// processes on 127.0.0.1 port 0; each is ready when it prints its "listening on HOST:PORT" line
// on stdout (the services' contract), and is stopped with SIGTERM, then SIGKILL after
// kStopGraceS. The children are also killed when the parent is interrupted (InstallStopHandler:
// SIGINT/SIGTERM SIGKILL them and exit 128 + signal) and when it dies (PR_SET_PDEATHSIG).
// Linux only (fork/exec, prctl).
//
//   pmon::demo::InstallStopHandler();
//   pmon::demo::ChildProcess monitor;
//   absl::Status st = monitor.Start({"/opt/pmon/bin/pmon-monitor", "--listen", "127.0.0.1:0"},
//                                   "out/pmon-monitor.log", 20.0);
//   if (st.ok()) Connect(monitor.address());  // "127.0.0.1:40123"
//   // … on an RPC failure, monitor.CheckAlive() says whether (and how) the child died.
//
// Threading: a ChildProcess is used from one thread. At most kMaxChildren run at once (the signal
// handler reads a fixed table of pids).

#include <sys/types.h>

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace pmon::demo {

inline constexpr int kMaxChildren = 8;
inline constexpr double kStopGraceS = 3.0;

// SIGINT and SIGTERM kill every running ChildProcess (SIGKILL) and exit 128 + signal.
void InstallStopHandler();

class ChildProcess {
 public:
  ChildProcess() = default;
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;
  ~ChildProcess() { Stop(); }

  // Starts argv[0] (a path) with `argv`, its stdout on a pipe and its stderr into `log`
  // (truncated first), and waits up to `timeout_s` for its listening line. Errors: UNAVAILABLE if
  // the child exits first (with its exit code or signal and the log's path), DEADLINE_EXCEEDED if
  // no listening line came in time, INVALID_ARGUMENT for a malformed listening line,
  // RESOURCE_EXHAUSTED if kMaxChildren already run, INTERNAL if pipe/fork fail.
  absl::Status Start(const std::vector<std::string>& argv, const std::filesystem::path& log,
                     double timeout_s);
  // OK while the child runs; UNAVAILABLE naming the child, how it ended and its log once it has
  // exited or was killed. FAILED_PRECONDITION if it was never started.
  absl::Status CheckAlive();
  // SIGTERM, then SIGKILL after kStopGraceS; idempotent.
  void Stop();

  const std::string& name() const { return name_; }
  const std::string& address() const { return address_; }  // HOST:PORT once started
  pid_t pid() const { return pid_; }                       // -1 unless running

 private:
  absl::Status Ended(int wait_status);

  std::string name_, address_;
  std::filesystem::path log_;
  pid_t pid_ = -1;
  int fd_ = -1, slot_ = -1;
  std::string ended_;  // how it ended, once reaped
};

}  // namespace pmon::demo
