// One idea at some length (~650 lines): the proxy of plugin_proxy.h — spawning a host, the calls
// of MonitorPlugin over the wire with their deadlines, and the supervisor that restarts and
// replays. They share the Process and Channel state defined here; the answers a Prefetch keeps are
// in prefetch_answers.h.
#include "plugin_proxy.h"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <functional>
#include <stdexcept>

#include "pmon/framework/fusion_calibration.h"
#include "pmon/framework/status.h"
#include "pmon/paths/paths.h"
#include "prefetch_answers.h"

extern char** environ;

namespace pmon::monitor {
namespace fs = std::filesystem;
using plugin_host::IoResult;
using plugin_host::Op;
using plugin_host::Reader;
using plugin_host::SteadyNs;
using plugin_host::Writer;

namespace {

constexpr std::int64_t kMs = 1'000'000;
// A restarted host that lives this long resets the back-off to its minimum.
constexpr std::int64_t kStableNs = 30'000 * kMs;
// How often the supervisor looks for a host that died while no call was in flight.
constexpr auto kIdleCheck = std::chrono::milliseconds(200);

std::string DescribeWait(int status) {
  if (WIFSIGNALED(status)) {
    const int sig = WTERMSIG(status);
    return "died on signal " + std::to_string(sig) + " (" + strsignal(sig) + ")";
  }
  if (WIFEXITED(status)) return "exited with status " + std::to_string(WEXITSTATUS(status));
  return "ended (wait status " + std::to_string(status) + ")";
}

}  // namespace

struct PluginProxy::Channel {
  int fd = -1;
  std::timed_mutex mu;
  std::vector<char> out, in;
  ~Channel() {
    if (fd >= 0) ::close(fd);
  }
};

struct PluginProxy::Process {
  pid_t pid = -1;
  std::int64_t started_ns = 0;
  std::vector<std::unique_ptr<Channel>> ch;
  std::atomic<bool> dead{false};
  std::string namespaces;  // from its Hello

  // kill and waitpid never race: a reaped pid may belong to another process.
  std::mutex reap_mu;
  bool reaped = false;
  int status = 0;

  void Kill() {
    std::lock_guard l(reap_mu);
    if (!reaped && pid > 0) ::kill(pid, SIGKILL);
  }
  // Blocks until the process is gone; only after Kill or end of stream.
  std::string Reap() {
    std::lock_guard l(reap_mu);
    if (!reaped && pid > 0) {
      while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
      }
      reaped = true;
    }
    return DescribeWait(status);
  }
  bool TryReap() {
    std::lock_guard l(reap_mu);
    if (!reaped && pid > 0 && ::waitpid(pid, &status, WNOHANG) == pid) reaped = true;
    return reaped;
  }
};

PluginProxy::PluginProxy(fs::path file, std::vector<fs::path> dirs, IsolationOptions options)
    : file_(std::move(file)), dirs_(std::move(dirs)), options_(std::move(options)) {
  binary_ = options_.host_binary.empty() ? paths::ExecutableDir() / "pmon-plugin-host"
                                         : options_.host_binary;
  channels_ = options_.channels > 0
                  ? options_.channels
                  : std::clamp(static_cast<int>(std::thread::hardware_concurrency()), 2, 8);
}

absl::StatusOr<std::shared_ptr<PluginProxy>> PluginProxy::Start(fs::path file,
                                                                std::vector<fs::path> dirs,
                                                                IsolationOptions options) {
  std::shared_ptr<PluginProxy> p(new PluginProxy(std::move(file), std::move(dirs), std::move(options)));
  std::error_code ec;
  if (!fs::is_regular_file(p->binary_, ec)) {
    return absl::FailedPreconditionError(
        "pmon-plugin-host not found at " + p->binary_.string() +
        " (build the pmon-plugin-host target, or run the plugins in process with "
        "--plugin-isolation in-process)");
  }
  PMON_ASSIGN_OR_RETURN(p->current_, p->Spawn(&p->info_));
  p->supervisor_ = std::thread([raw = p.get()] { raw->Supervise(); });
  return p;
}

PluginProxy::~PluginProxy() {
  {
    std::lock_guard l(mu_);
    stopping_ = true;
  }
  cv_.notify_all();
  if (supervisor_.joinable()) supervisor_.join();
  if (current_) {
    current_->Kill();
    current_->Reap();
  }
}

absl::StatusOr<std::shared_ptr<PluginProxy::Process>> PluginProxy::Spawn(PluginInfo* info) {
  auto proc = std::make_shared<Process>();
  std::vector<int> child;
  auto close_child = [&] {
    for (int fd : child) ::close(fd);
    child.clear();
  };
  for (int i = 0; i < channels_; ++i) {
    int sv[2];
    if (::socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, sv) != 0) {
      close_child();
      return absl::UnavailableError(std::string("socketpair: ") + strerror(errno));
    }
    auto& ch = proc->ch.emplace_back(std::make_unique<Channel>());
    ch->fd = sv[0];
    ::fcntl(sv[0], F_SETFL, ::fcntl(sv[0], F_GETFL) | O_NONBLOCK);
    // Above every target fd (3…), so the child's dup2s never overwrite a source.
    const int high = ::fcntl(sv[1], F_DUPFD_CLOEXEC, 3 + channels_);
    ::close(sv[1]);
    if (high < 0) {
      close_child();
      return absl::UnavailableError(std::string("fcntl: ") + strerror(errno));
    }
    child.push_back(high);
  }
  std::vector<std::string> args = {binary_.string(), "--plugin", file_.string()};
  for (const auto& d : dirs_) args.insert(args.end(), {"--plugin-dir", d.string()});
  for (int i = 0; i < channels_; ++i) args.insert(args.end(), {"--fd", std::to_string(3 + i)});
  args.insert(args.end(), {"--parent", std::to_string(::getpid())});
  args.insert(args.end(), {"--memory-limit-mb", std::to_string(options_.memory_limit_mb)});
  args.insert(args.end(), {"--syscall-filter", options_.syscall_filter ? "on" : "off"});
  args.insert(args.end(), {"--namespaces", options_.namespaces ? "on" : "off"});
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);

  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  for (int i = 0; i < channels_; ++i) posix_spawn_file_actions_adddup2(&fa, child[i], 3 + i);
  posix_spawnattr_t attr;
  posix_spawnattr_init(&attr);
  // The server blocks SIGINT/SIGTERM for its signal thread: the host gets a clean mask and
  // defaults, and a process group of its own so a terminal's ^C reaches only the server, which
  // then closes its channels.
  sigset_t none, defaults;
  sigemptyset(&none);
  sigemptyset(&defaults);
  for (int s : {SIGPIPE, SIGINT, SIGTERM, SIGHUP, SIGCHLD, SIGUSR1, SIGUSR2}) sigaddset(&defaults, s);
  posix_spawnattr_setsigmask(&attr, &none);
  posix_spawnattr_setsigdefault(&attr, &defaults);
  posix_spawnattr_setpgroup(&attr, 0);
  posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETSIGMASK | POSIX_SPAWN_SETSIGDEF |
                                      POSIX_SPAWN_SETPGROUP);
  const int rc = posix_spawn(&proc->pid, binary_.c_str(), &fa, &attr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  posix_spawnattr_destroy(&attr);
  close_child();
  if (rc != 0) {
    proc->pid = -1;
    return absl::UnavailableError("cannot start " + binary_.string() + ": " + strerror(rc));
  }
  proc->started_ns = SteadyNs();

  // The Hello: the plugin's info, or why it could not be loaded.
  const std::string who = "plugin host for " + file_.string() + " (pid " + std::to_string(proc->pid) + ")";
  Channel& ch = *proc->ch[0];
  Op op{};
  const IoResult r =
      plugin_host::ReadFrame(ch.fd, &op, &ch.in, SteadyNs() + options_.call_deadline_ms * kMs);
  if (r == IoResult::kTimeout) {
    proc->Kill();
    proc->Reap();
    return absl::DeadlineExceededError(who + " did not load the plugin within " +
                                       std::to_string(options_.call_deadline_ms) + " ms");
  }
  if (r != IoResult::kOk || op != Op::kHello) {
    proc->Kill();  // harmless when it is dead already
    return absl::UnavailableError(who + " " + proc->Reap() + " while loading the plugin");
  }
  Reader in(ch.in);
  absl::Status loaded = plugin_host::GetStatus(in);
  const auto wire = in.Get<std::uint32_t>(), api = in.Get<std::uint32_t>(),
             sample = in.Get<std::uint32_t>();
  if (!loaded.ok()) {
    proc->Reap();
    return loaded;
  }
  PluginInfo got = plugin_host::GetInfo(in);
  in.Get<std::uint8_t>();  // trained: a fresh instance is configured and trained by the caller
  proc->namespaces = in.Str();
  if (!in.done() || wire != plugin_host::kWireVersion || api != kMonitorApiVersion ||
      sample != sizeof(Sample)) {
    proc->Kill();
    proc->Reap();
    return absl::FailedPreconditionError(
        who + " speaks wire " + std::to_string(wire) + ", API " + std::to_string(api) +
        ", sizeof(Sample) " + std::to_string(sample) + "; this server: " +
        std::to_string(plugin_host::kWireVersion) + ", " + std::to_string(kMonitorApiVersion) +
        ", " + std::to_string(sizeof(Sample)) + " (pmon-plugin-host is from another build)");
  }
  if (info != nullptr) *info = std::move(got);
  return proc;
}

std::shared_ptr<PluginProxy::Process> PluginProxy::Current() const {
  std::lock_guard l(mu_);
  return current_;
}

void PluginProxy::MarkDown(const std::shared_ptr<Process>& p, std::string why, bool kill) const {
  if (p->dead.exchange(true)) return;
  if (kill) p->Kill();
  {
    std::lock_guard l(mu_);
    if (current_ != p || down_) return;
    down_ = true;
    down_why_ = std::move(why);
    down_at_ns_ = SteadyNs();
  }
  cv_.notify_all();
}

absl::Status PluginProxy::Down(std::string_view what) const {
  std::lock_guard l(mu_);
  return absl::UnavailableError("plugin '" + info_.name + "': " + std::string(what) +
                                " while its plugin host is down (restarting; last fault: " +
                                (down_ ? down_why_ : last_fault_) + ")");
}

PluginProxy::CallResult PluginProxy::Call(const std::shared_ptr<Process>& p, Channel& ch,
                                          std::int64_t deadline_ns, std::int64_t budget_ms,
                                          std::string_view what) const {
  round_trips_.fetch_add(1, std::memory_order_relaxed);
  const Op sent = [&] {
    std::uint32_t o = 0;
    std::memcpy(&o, ch.out.data() + 4, 4);
    return static_cast<Op>(o);
  }();
  IoResult r = plugin_host::WriteFrame(ch.fd, ch.out, deadline_ns);
  Op op{};
  if (r == IoResult::kOk) r = plugin_host::ReadFrame(ch.fd, &op, &ch.in, deadline_ns);
  if (r == IoResult::kOk && op != sent) r = IoResult::kError;
  if (r == IoResult::kOk) return CallResult::kOk;
  if (r == IoResult::kTimeout) {
    MarkDown(p, std::string(what) + " exceeded its deadline of " + std::to_string(budget_ms) +
                    " ms; the plugin host was killed", true);
    return CallResult::kDeadline;
  }
  MarkDown(p, std::string(what) + ": " + plugin_host::IoResultName(r), true);
  return CallResult::kDown;
}

absl::StatusOr<PluginProxy::Channel*> PluginProxy::AdminCall(std::shared_ptr<Process>* p,
                                                             std::int64_t deadline_ms,
                                                             std::string_view what,
                                                             std::vector<char>& request) const {
  if (!*p || (*p)->dead) return Down(what);
  Channel& ch = *(*p)->ch[0];
  const std::int64_t deadline = SteadyNs() + deadline_ms * kMs;
  if (!ch.mu.try_lock_until(std::chrono::steady_clock::time_point(std::chrono::nanoseconds(deadline)))) {
    return absl::DeadlineExceededError("plugin '" + info_.name + "': " + std::string(what) +
                                       " waited " + std::to_string(deadline_ms) +
                                       " ms for its channel");
  }
  std::lock_guard l(ch.mu, std::adopt_lock);
  ch.out.swap(request);
  switch (Call(*p, ch, deadline, deadline_ms, what)) {
    case CallResult::kOk:
      request.swap(ch.in);  // the caller reads the reply from `request`
      return &ch;
    case CallResult::kDeadline:
      return absl::DeadlineExceededError("plugin '" + info_.name + "': " + std::string(what) +
                                         " did not finish within " + std::to_string(deadline_ms) +
                                         " ms; its plugin host was killed and is restarting");
    case CallResult::kDown:
      break;
  }
  std::lock_guard m(mu_);
  return absl::UnavailableError("plugin '" + info_.name + "': its plugin host died during " +
                                std::string(what) + " (" + down_why_ + "); it is restarting");
}

namespace {

absl::Status Malformed(std::string_view what) {
  return absl::InternalError("plugin host: malformed " + std::string(what) + " reply");
}

// What a plugin threw that was not a std::exception, thrown again as such.
struct ForeignThrow {};

// The reply's first byte: the plugin answered, or threw (thrown again here, at the caller's
// GuardedMonitor, as in process).
void RethrowIfThrown(Reader& r) {
  switch (r.Get<std::uint8_t>()) {
    case plugin_host::kThrew:
      throw std::runtime_error(r.Str());
    case plugin_host::kThrewOther:
      throw ForeignThrow{};
    default:
      return;
  }
}

std::vector<char> ConfigureRequest(std::string_view json, const TaskModel& task) {
  std::vector<char> req;
  Writer w(&req, Op::kConfigure);
  w.Str(json);
  w.Str(task.proto().SerializeAsString());
  return req;
}

std::vector<char> LoadModelRequest(std::string_view bytes) {
  std::vector<char> req;
  Writer w(&req, Op::kLoadModel);
  w.Str(bytes);
  return req;
}

}  // namespace

absl::Status PluginProxy::StatusCall(const std::shared_ptr<Process>& p, std::vector<char>& req,
                                     std::string_view what, bool* trained) const {
  std::shared_ptr<Process> target = p;
  PMON_RETURN_IF_ERROR(AdminCall(&target, options_.call_deadline_ms, what, req).status());
  Reader r(req);
  RethrowIfThrown(r);
  absl::Status s = plugin_host::GetStatus(r);
  *trained = r.Get<std::uint8_t>() != 0;
  if (!r.done()) return Malformed(what);
  return s;
}

absl::Status PluginProxy::Configure(std::string_view json, const TaskModel& task) {
  std::lock_guard admin(admin_mu_);
  std::vector<char> req = ConfigureRequest(json, task);
  bool trained = false;
  absl::Status s = StatusCall(Current(), req, "Configure", &trained);
  configured_ = s.ok();
  config_json_ = json;
  task_ = &task;
  model_.clear();
  trained_ = s.ok() && trained;
  return s;
}

absl::StatusOr<TrainReport> PluginProxy::Train(const TrainingSet& set) {
  std::lock_guard admin(admin_mu_);
  std::shared_ptr<Process> p = Current();
  std::vector<char> req;
  Writer w(&req, Op::kTrain);
  w.Put(static_cast<std::uint32_t>(set.examples.size()));
  for (const LabelledWindow& ex : set.examples) {
    w.Put(static_cast<std::int32_t>(ex.event));
    plugin_host::PutWindow(w, ex.window);
  }
  PMON_RETURN_IF_ERROR(AdminCall(&p, options_.train_deadline_ms, "Train", req).status());
  Reader r(req);
  RethrowIfThrown(r);
  absl::Status s = plugin_host::GetStatus(r);
  TrainReport report;
  if (s.ok()) report = plugin_host::GetTrainReport(r);
  const bool trained = r.Get<std::uint8_t>() != 0;
  if (!r.done()) return Malformed("Train");
  if (!s.ok()) return s;
  trained_ = trained;
  // Kept for a restart: the model as the plugin saves it.
  std::vector<char> save;
  Writer ws(&save, Op::kSaveModel);
  model_.clear();
  if (AdminCall(&p, options_.call_deadline_ms, "SaveModel", save).ok()) {
    Reader rs(save);
    if (rs.Get<std::uint8_t>() == plugin_host::kReplied && plugin_host::GetStatus(rs).ok()) {
      model_ = rs.Str();
    }
  }
  return report;
}

PluginProxy::Channel* PluginProxy::Acquire(const std::shared_ptr<Process>& p,
                                           std::int64_t deadline_ns) const {
  thread_local const std::size_t hint = std::hash<std::thread::id>{}(std::this_thread::get_id());
  const std::size_t n = p->ch.size();
  for (std::size_t i = 0; i < n; ++i) {
    Channel* c = p->ch[(hint + i) % n].get();
    if (c->mu.try_lock()) return c;
  }
  Channel* c = p->ch[hint % n].get();
  if (!c->mu.try_lock_until(
          std::chrono::steady_clock::time_point(std::chrono::nanoseconds(deadline_ns)))) {
    return nullptr;
  }
  return c;
}

void PluginProxy::Prefetch(const EventWindow& window,
                           std::span<const std::span<const int>> sets) const {
  Prefetched* slot = PrefetchSlot(this, true);
  slot->count = 0;
  if (sets.empty() || sets.size() > plugin_host::kMaxRecognizeSets || window.samples.empty()) {
    return;
  }
  const std::shared_ptr<Process> p = Current();
  if (!p || p->dead) return;
  const std::int64_t deadline = SteadyNs() + options_.recognize_deadline_ms * kMs;
  Channel* ch = Acquire(p, deadline);
  if (!ch) return;
  std::lock_guard l(ch->mu, std::adopt_lock);
  Writer w(&ch->out, Op::kRecognizeMany);
  plugin_host::PutWindow(w, window);
  w.Put(static_cast<std::uint32_t>(sets.size()));
  for (std::span<const int> set : sets) {
    w.Span(set);
    w.Put(static_cast<std::uint32_t>(set.size()));
  }
  // A deadline or a dead host marks the process down here; the Recognize calls then answer
  // kUnavailable at once, as after any fault.
  if (Call(p, *ch, deadline, options_.recognize_deadline_ms, "Recognize") != CallResult::kOk) {
    return;
  }
  Reader r(ch->in);
  if (r.Get<std::uint8_t>() != plugin_host::kReplied) return;  // threw: Recognize meets it again
  if (r.Get<std::uint32_t>() != sets.size()) return;
  if (slot->answers.size() < sets.size()) slot->answers.resize(sets.size());
  for (std::size_t i = 0; i < sets.size(); ++i) {
    Prefetched::Answer& a = slot->answers[i];
    a.set.assign(sets[i].begin(), sets[i].end());
    a.code = r.Get<std::int32_t>();
    a.best = r.Get<std::int32_t>();
    a.confidence = r.Get<double>();
    a.compute_ns = r.Get<std::int64_t>();
    a.cpu_ns = r.Get<std::int64_t>();
    const std::uint32_t k = r.Count(sizeof(double));
    if (!r.ok() || k != sets[i].size() || a.code < 0 ||
        a.code > static_cast<int>(RecognizeCode::kInternal)) {
      return;  // not kept: the Recognize calls ask one at a time (and meet the fault)
    }
    a.scores.resize(k);
    r.Raw(a.scores.data(), k * sizeof(double));
    a.used = false;
  }
  if (!r.done()) return;
  slot->samples = window.samples.data();
  slot->size = window.samples.size();
  slot->onset = window.onset_index;
  slot->features = window.features.data;
  slot->first_ns = window.samples.front().stamp_ns;
  slot->last_ns = window.samples.back().stamp_ns;
  slot->count = sets.size();
}

void PluginProxy::DropPrefetch() const {
  if (Prefetched* slot = PrefetchSlot(this, false)) slot->count = 0;
}

RecognizeCode PluginProxy::Recognize(const EventWindow& window, std::span<const int> admissible,
                                     Recognition& out) const {
  if (Prefetched* slot = PrefetchSlot(this, false); slot && slot->count && slot->Same(window)) {
    for (std::size_t i = 0; i < slot->count; ++i) {
      Prefetched::Answer& a = slot->answers[i];
      if (a.used || a.scores.size() != out.log_scores.size() ||
          !std::equal(a.set.begin(), a.set.end(), admissible.begin(), admissible.end())) {
        continue;
      }
      a.used = true;
      std::copy(a.scores.begin(), a.scores.end(), out.log_scores.begin());
      out.best = a.best;
      out.confidence = a.confidence;
      out.compute_ns = a.compute_ns;
      RemoteCpuNs() = a.cpu_ns;
      return static_cast<RecognizeCode>(a.code);
    }
  }
  const std::shared_ptr<Process> p = Current();
  if (!p || p->dead) return RecognizeCode::kUnavailable;
  const std::int64_t deadline = SteadyNs() + options_.recognize_deadline_ms * kMs;
  Channel* ch = Acquire(p, deadline);
  if (!ch) return RecognizeCode::kDeadlineExceeded;
  std::lock_guard l(ch->mu, std::adopt_lock);
  Writer w(&ch->out, Op::kRecognize);
  plugin_host::PutWindow(w, window);
  w.Span(admissible);
  w.Put(static_cast<std::uint32_t>(out.log_scores.size()));
  switch (Call(p, *ch, deadline, options_.recognize_deadline_ms, "Recognize")) {
    case CallResult::kOk:
      break;
    case CallResult::kDeadline:
      return RecognizeCode::kDeadlineExceeded;
    case CallResult::kDown:
      return RecognizeCode::kUnavailable;
  }
  Reader r(ch->in);
  RethrowIfThrown(r);
  const auto code = r.Get<std::int32_t>();
  const auto best = r.Get<std::int32_t>();
  const auto confidence = r.Get<double>();
  const auto compute_ns = r.Get<std::int64_t>();
  const auto cpu_ns = r.Get<std::int64_t>();
  const std::uint32_t k = r.Count(sizeof(double));
  if (!r.ok() || k > out.log_scores.size() || code < 0 ||
      code > static_cast<int>(RecognizeCode::kInternal)) {
    MarkDown(p, "Recognize: malformed reply", true);
    return RecognizeCode::kUnavailable;
  }
  r.Raw(out.log_scores.data(), k * sizeof(double));
  out.best = best;
  out.confidence = confidence;
  out.compute_ns = compute_ns;
  RemoteCpuNs() = cpu_ns;  // calibration's cost of this monitor (fusion_calibration.h)
  return static_cast<RecognizeCode>(code);
}

absl::StatusOr<std::string> PluginProxy::SaveModel() const {
  std::lock_guard admin(admin_mu_);
  std::shared_ptr<Process> p = Current();
  std::vector<char> req;
  Writer w(&req, Op::kSaveModel);
  PMON_RETURN_IF_ERROR(AdminCall(&p, options_.call_deadline_ms, "SaveModel", req).status());
  Reader r(req);
  RethrowIfThrown(r);
  absl::Status s = plugin_host::GetStatus(r);
  std::string blob = s.ok() ? r.Str() : std::string();
  if (!r.done()) return Malformed("SaveModel");
  if (!s.ok()) return s;
  return blob;
}

absl::Status PluginProxy::LoadModel(std::string_view bytes) {
  std::lock_guard admin(admin_mu_);
  std::vector<char> req = LoadModelRequest(bytes);
  bool trained = false;
  absl::Status s = StatusCall(Current(), req, "LoadModel", &trained);
  if (s.ok()) {
    model_ = bytes;
    trained_ = trained;
  }
  return s;
}

absl::Status PluginProxy::Replay(const std::shared_ptr<Process>& p) {
  bool trained = false;
  try {
    if (configured_ && task_ != nullptr) {
      std::vector<char> req = ConfigureRequest(config_json_, *task_);
      PMON_RETURN_IF_ERROR(StatusCall(p, req, "Configure on restart", &trained));
    }
    if (!model_.empty()) {
      std::vector<char> req = LoadModelRequest(model_);
      PMON_RETURN_IF_ERROR(StatusCall(p, req, "LoadModel on restart", &trained));
    }
  } catch (...) {
    return absl::InternalError("the plugin threw while its configuration and model were replayed");
  }
  return absl::OkStatus();
}

void PluginProxy::Supervise() {
  std::int64_t backoff_ms = options_.restart_backoff_min_ms;
  std::unique_lock l(mu_);
  while (!stopping_) {
    cv_.wait_for(l, kIdleCheck, [&] { return stopping_ || down_; });
    if (stopping_) break;
    if (!down_) {
      std::shared_ptr<Process> p = current_;
      l.unlock();
      const bool exited = p && p->TryReap();
      if (exited) MarkDown(p, "noticed while idle", false);
      l.lock();
      continue;
    }
    std::shared_ptr<Process> old = current_;
    const std::string why = down_why_;
    const std::int64_t at = down_at_ns_;
    l.unlock();
    std::string fault;
    if (old) {
      fault = "plugin host (pid " + std::to_string(old->pid) + ") " + old->Reap() + "; " + why;
      if (SteadyNs() - old->started_ns > kStableNs) backoff_ms = options_.restart_backoff_min_ms;
    } else {
      fault = why;
    }
    l.lock();
    last_fault_ = fault;
    if (cv_.wait_for(l, std::chrono::milliseconds(backoff_ms), [&] { return stopping_; })) break;
    l.unlock();
    backoff_ms = std::min(2 * backoff_ms, options_.restart_backoff_max_ms);
    absl::StatusOr<std::shared_ptr<Process>> next = Spawn();
    absl::Status s = next.status();
    {
      std::lock_guard admin(admin_mu_);
      if (s.ok()) s = Replay(*next);
      l.lock();
      if (s.ok()) {
        current_ = *next;
        down_ = false;
        ++restarts_;
        last_recovery_ms_ = static_cast<double>(SteadyNs() - at) / kMs;
        continue;
      }
    }
    if (next.ok()) {
      (*next)->Kill();
      (*next)->Reap();
    }
    current_ = nullptr;
    down_why_ = "restart failed: " + std::string(s.message());
    last_fault_ = fault + "; " + down_why_;
  }
}

IsolationReport PluginProxy::Report() const {
  std::lock_guard l(mu_);
  IsolationReport r;
  r.up = current_ && !current_->dead && !down_;
  r.pid = current_ ? current_->pid : 0;
  r.restarts = restarts_;
  r.last_fault = down_ && last_fault_.empty() ? down_why_ : last_fault_;
  r.last_recovery_ms = last_recovery_ms_;
  r.round_trips = round_trips_.load(std::memory_order_relaxed);
  if (current_) r.namespaces = current_->namespaces;
  return r;
}

}  // namespace pmon::monitor
