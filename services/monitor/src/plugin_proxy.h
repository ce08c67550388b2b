#pragma once
// A MonitorPlugin that forwards every call to a pmon-plugin-host child process over the wire of
// services/plugin_host (pmon/plugin_host/wire.h), with a deadline per call. docs/isolation.md.
//
// Faults. A call that meets end of stream (the host died: SIGSEGV, SIGABRT, SIGBUS, …) or its
// deadline (the host is hung: it is killed) marks the process down; until a new one serves,
// Recognize returns kUnavailable at once (kDeadlineExceeded for the call that timed out) and the
// other calls UNAVAILABLE naming the last fault. A supervisor thread reaps the process (the wait
// status names the signal), waits the back-off, spawns a new host and replays the last
// Configure and the model (the last LoadModel's bytes, or the model saved right after a Train),
// so the plugin is back with its model; the back-off doubles while restarts keep failing or
// the restarted process dies again within 30 s, and starts over after that. A process that dies
// while idle is noticed within 200 ms.
//
// Throws. What the plugin throws in its process is thrown again here (a std::runtime_error with
// its what(), or a non-standard exception), so the caller's GuardedMonitor marks it faulted with
// the same message as in process. Nothing else here throws.
//
// trained() is the plugin's logical state (a model exists and is replayed on restart), not
// whether the process is up right now: a guard made while the host restarts must still start in
// "trained" (GuardedMonitor), or it would answer kNotTrained after the plugin came back.
//
// Belief states in one trip. Prefetch (window_prefetch.h) sends one window with several admissible
// sets as one kRecognizeMany; the host scores each as Recognize would, and this thread's next
// Recognize calls for that window and those sets answer from the reply without a round trip.
//
// Threading: as monitor_plugin.h. Recognize runs concurrently over `channels` sockets (one
// thread each in the host); a caller takes a free channel, or waits for one within its
// deadline (a wait that times out returns kDeadlineExceeded without killing the host: the
// process is not known to be hung). Allocation: Recognize allocates only while its channel's
// buffers grow to the largest window seen.
//
// Start spawns the first process and fails (the server stays up) when it cannot be started or
// dies loading the library, e.g. a constructor that aborts: UNAVAILABLE "... died on signal 6
// (Aborted) while loading ...".
//
//   auto p = PluginProxy::Start(file, dirs, options);   // spawns pmon-plugin-host
//   p.value()->Configure("{}", task);
//   RecognizeCode c = p.value()->Recognize(window, admissible, out);

#include <sys/types.h>

#include <atomic>
#include <condition_variable>
#include <filesystem>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "pmon/framework/monitor_plugin.h"
#include "pmon/framework/window_prefetch.h"
#include "pmon/monitor/plugin_isolation.h"
#include "pmon/plugin_host/wire.h"

namespace pmon::monitor {

class PluginProxy final : public MonitorPlugin, public WindowPrefetch {
 public:
  static absl::StatusOr<std::shared_ptr<PluginProxy>> Start(
      std::filesystem::path file, std::vector<std::filesystem::path> plugin_dirs,
      IsolationOptions options);
  ~PluginProxy() override;

  PluginInfo Info() const override { return info_; }
  absl::Status Configure(std::string_view json, const TaskModel& task) override;
  absl::StatusOr<TrainReport> Train(const TrainingSet& set) override;
  bool trained() const override { return trained_.load(); }
  RecognizeCode Recognize(const EventWindow& window, std::span<const int> admissible,
                          Recognition& out) const override;
  absl::StatusOr<std::string> SaveModel() const override;
  absl::Status LoadModel(std::string_view bytes) override;
  // One kRecognizeMany round trip for all of `sets`; the Recognize calls of this thread for the
  // same window and those sets then answer from it (window_prefetch.h).
  void Prefetch(const EventWindow& window,
                std::span<const std::span<const int>> sets) const override;
  void DropPrefetch() const override;

  IsolationReport Report() const;

 private:
  struct Channel;
  struct Process;
  // One request/reply on a channel of `p`; on end of stream or deadline marks `p` down.
  enum class CallResult { kOk, kDown, kDeadline };
  CallResult Call(const std::shared_ptr<Process>& p, Channel& ch, std::int64_t deadline_ns,
                  std::int64_t budget_ms, std::string_view what) const;
  // A free channel of `p`, locked (the caller adopts the lock); nullptr if none frees up by the
  // deadline.
  Channel* Acquire(const std::shared_ptr<Process>& p, std::int64_t deadline_ns) const;
  // A new host process, its Hello read; `info` receives the plugin's.
  absl::StatusOr<std::shared_ptr<Process>> Spawn(PluginInfo* info = nullptr);
  std::shared_ptr<Process> Current() const;
  absl::Status Down(std::string_view what) const;  // UNAVAILABLE for the admin calls
  void MarkDown(const std::shared_ptr<Process>& p, std::string why, bool kill) const;
  // Admin call on channel 0 of the current process; the reply in ch.in on kOk.
  absl::StatusOr<Channel*> AdminCall(std::shared_ptr<Process>* p, std::int64_t deadline_ms,
                                     std::string_view what, std::vector<char>& request) const;
  // A request whose reply is a status and the trained flag, on channel 0 of `p`.
  absl::Status StatusCall(const std::shared_ptr<Process>& p, std::vector<char>& request,
                          std::string_view what, bool* trained) const;
  absl::Status Replay(const std::shared_ptr<Process>& p);  // admin_mu_ held
  void Supervise();

  PluginProxy(std::filesystem::path file, std::vector<std::filesystem::path> dirs,
              IsolationOptions options);

  const std::filesystem::path file_;
  const std::vector<std::filesystem::path> dirs_;
  const IsolationOptions options_;
  std::filesystem::path binary_;
  int channels_ = 2;
  PluginInfo info_;

  // What a restart replays. Under admin_mu_.
  mutable std::mutex admin_mu_;
  bool configured_ = false;
  std::string config_json_;
  const TaskModel* task_ = nullptr;
  std::string model_;
  std::atomic<bool> trained_{false};
  mutable std::atomic<std::uint64_t> round_trips_{0};  // requests sent, every op (Report)

  // The process, its fault and the supervisor's state. Under mu_.
  mutable std::mutex mu_;
  mutable std::condition_variable cv_;
  mutable std::shared_ptr<Process> current_;
  mutable bool down_ = false;
  mutable std::string down_why_;
  mutable std::int64_t down_at_ns_ = 0;
  bool stopping_ = false;
  std::uint64_t restarts_ = 0;
  std::string last_fault_;
  double last_recovery_ms_ = 0;
  std::thread supervisor_;
};

}  // namespace pmon::monitor
