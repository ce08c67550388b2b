// pmon-plugin-host: one monitor plugin in a process of its own (docs/isolation.md). Started by the
// monitor server's PluginProxy, never by hand:
//
//   pmon-plugin-host --plugin FILE --plugin-dir DIR [--plugin-dir DIR…] --fd 3 [--fd 4…]
//                    --parent PID [--memory-limit-mb N] [--syscall-filter on|off]
//                    [--namespaces on|off]
//
// It loads FILE with the engine's PluginLoader (the same directory and ELF checks as in process),
// sends a Hello on the first fd (the plugin's info, or why it could not be loaded), then serves
// the wire (pmon/plugin_host/wire.h) on every fd, one thread each. What a plugin throws is caught
// here and sent back as such, and the proxy throws it again at the server's GuardedMonitor, which
// marks the plugin faulted exactly as in process (the lifecycle is the server's guard's too). A
// plugin that crashes takes only this process with it, and the server sees end of stream.
//
// Before the plugin is loaded, the host limits itself (ApplyLimits): no core dumps, no_new_privs
// (no exec of it can gain privileges), and an address space of N MiB (RLIMIT_AS, default from the
// server: 4096; 0 none), so a plugin that allocates without bound gets std::bad_alloc in its call
// (sent back as a throw) rather than the machine's memory. A sanitizer build already maps
// terabytes of shadow at start: then the address-space limit cannot work and is left off, with a
// line on stderr.
//
// Namespaces (EnterNamespaces, `--namespaces on`, the default): first of all, while the process
// has one thread, the host unshares a user namespace and in it a network and an IPC namespace of
// its own. The network namespace is empty (a loopback that is down), so whatever a plugin opens
// reaches no one, filter or not; the IPC namespace holds no System V object of the machine's. Where the kernel
// or a container forbids it (unshare fails), the host serves without them; the Hello says which
// it has ("user, net, ipc", or "none: unshare: …"), and the server reports it
// (PluginStatus.isolation.namespaces).
//
// It exits when any fd reaches end of stream (the server closed it, or died) and when its parent
// is no longer PID (checked every 200 ms, so a host stuck in a hung plugin does not outlive the
// server). Exit codes: 0 on end of stream, 2 bad arguments, 3 the plugin could not be loaded.
// `pmon-plugin-host --version` and `--help` print a line and exit 0, as every pmon binary does.
#include <sched.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <time.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <iostream>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "pmon/framework/plugin_loader.h"
#include "pmon/plugin_host/address_space.h"
#include "pmon/plugin_host/wire.h"
#include "syscall_filter.h"

namespace pmon::plugin_host {
namespace {

struct Args {
  std::string plugin;
  std::vector<std::filesystem::path> dirs;
  std::vector<int> fds;
  pid_t parent = 0;
  long long memory_limit_mb = 0;
  bool syscall_filter = true;
  bool namespaces = true;
};

bool ParseArgs(int argc, char** argv, Args* a) {
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string k = argv[i], v = argv[i + 1];
    if (k == "--plugin") {
      a->plugin = v;
    } else if (k == "--plugin-dir") {
      a->dirs.emplace_back(v);
    } else if (k == "--fd") {
      a->fds.push_back(std::atoi(v.c_str()));
    } else if (k == "--parent") {
      a->parent = static_cast<pid_t>(std::atol(v.c_str()));
    } else if (k == "--memory-limit-mb") {
      a->memory_limit_mb = std::atoll(v.c_str());
      if (a->memory_limit_mb < 0) return false;
    } else if (k == "--syscall-filter") {
      if (v != "on" && v != "off") return false;
      a->syscall_filter = v == "on";
    } else if (k == "--namespaces") {
      if (v != "on" && v != "off") return false;
      a->namespaces = v == "on";
    } else {
      return false;
    }
  }
  return argc % 2 == 1 && !a->plugin.empty() && !a->dirs.empty() && !a->fds.empty() &&
         a->parent > 0;
}

std::int64_t ThreadCpuNs() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return std::int64_t{ts.tv_sec} * 1'000'000'000 + ts.tv_nsec;
}

// The plugin as served, and every task it was configured with (a plugin may keep a pointer to its
// task until it is configured again, so none is ever dropped; there are few).
class Served {
 public:
  explicit Served(std::shared_ptr<MonitorPlugin> plugin) : plugin_(std::move(plugin)) {}

  // Handles one request; writes the reply into `out`: kReplied then the op's reply, or what the
  // plugin threw (kThrew + what(), kThrewOther).
  void Handle(Op op, Reader& in, std::vector<char>& out) {
    try {
      Call(op, in, out);
    } catch (const std::exception& e) {
      Writer w(&out, op);
      w.Put(kThrew);
      w.Str(e.what());
    } catch (...) {
      Writer w(&out, op);
      w.Put(kThrewOther);
    }
  }

  MonitorPlugin& plugin() { return *plugin_; }

 private:
  void Call(Op op, Reader& in, std::vector<char>& out) {
    switch (op) {
      case Op::kConfigure: {
        std::string json = in.Str();
        std::string task_bytes = in.Str();
        Writer w = Reply(&out, op);
        std::lock_guard admin(admin_mu_);
        pmon::v1::Task proto;
        if (!in.done() || !proto.ParseFromString(task_bytes)) {
          PutStatus(w, absl::InvalidArgumentError("plugin host: malformed Configure request"));
        } else if (absl::StatusOr<TaskModel> t = TaskModel::FromProto(std::move(proto)); !t.ok()) {
          PutStatus(w, t.status());
        } else {
          tasks_.push_back(std::move(*t));
          PutStatus(w, plugin_->Configure(json, tasks_.back()));
        }
        w.Put(static_cast<std::uint8_t>(plugin_->trained()));
        return;
      }
      case Op::kTrain: {
        const std::uint32_t n = in.Count(1);
        std::vector<WindowStorage> storage(n);
        std::vector<LabelledWindow> examples(n);
        for (std::uint32_t i = 0; i < n && in.ok(); ++i) {
          examples[i].event = in.Get<std::int32_t>();
          GetWindow(in, &storage[i], &examples[i].window);
        }
        Writer w = Reply(&out, op);
        std::lock_guard admin(admin_mu_);
        if (!in.done()) {
          PutStatus(w, absl::InvalidArgumentError("plugin host: malformed Train request"));
        } else {
          absl::StatusOr<TrainReport> r = plugin_->Train(TrainingSet{examples});
          PutStatus(w, r.status());
          if (r.ok()) PutTrainReport(w, *r);
        }
        w.Put(static_cast<std::uint8_t>(plugin_->trained()));
        return;
      }
      case Op::kRecognize: {
        thread_local WindowStorage storage;
        thread_local std::vector<int> admissible;
        EventWindow window;
        GetWindow(in, &storage, &window);
        in.CopyTo(&admissible);
        const std::uint32_t size = in.Get<std::uint32_t>();
        Writer w = Reply(&out, op);
        RecognizeInto(window, admissible, size, in.done(), w);
        return;
      }
      case Op::kRecognizeMany: {
        thread_local WindowStorage storage;
        thread_local std::vector<std::vector<int>> sets;
        thread_local std::vector<std::uint32_t> sizes;
        EventWindow window;
        GetWindow(in, &storage, &window);
        const std::uint32_t k = in.Get<std::uint32_t>();
        if (k > kMaxRecognizeSets) in.Fail();
        if (sets.size() < k && in.ok()) sets.resize(k);
        sizes.clear();
        for (std::uint32_t i = 0; i < k && in.ok(); ++i) {
          in.CopyTo(&sets[i]);
          sizes.push_back(in.Get<std::uint32_t>());
        }
        Writer w = Reply(&out, op);
        if (!in.done()) {  // malformed: no answers (the proxy then asks one set at a time)
          w.Put(std::uint32_t{0});
          return;
        }
        w.Put(k);
        for (std::uint32_t i = 0; i < k; ++i) RecognizeInto(window, sets[i], sizes[i], true, w);
        return;
      }
      case Op::kSaveModel: {
        Writer w = Reply(&out, op);
        std::lock_guard admin(admin_mu_);
        absl::StatusOr<std::string> blob = plugin_->SaveModel();
        PutStatus(w, blob.status());
        if (blob.ok()) w.Str(*blob);
        return;
      }
      case Op::kLoadModel: {
        std::string blob = in.Str();
        Writer w = Reply(&out, op);
        std::lock_guard admin(admin_mu_);
        PutStatus(w, in.done() ? plugin_->LoadModel(blob)
                               : absl::InvalidArgumentError("plugin host: malformed LoadModel"));
        w.Put(static_cast<std::uint8_t>(plugin_->trained()));
        return;
      }
      case Op::kHello:
        break;
    }
    Writer w = Reply(&out, op);
    PutStatus(w, absl::InvalidArgumentError("plugin host: unknown op " +
                                            std::to_string(static_cast<std::uint32_t>(op))));
  }

  // One Recognize of the plugin (when `valid`: the request decoded whole; else kBadInput) and its
  // answer as the kRecognize reply has it after the u8: code, best, confidence, compute_ns, cpu_ns,
  // log_scores[size].
  void RecognizeInto(const EventWindow& window, std::span<const int> admissible, std::uint32_t size,
                     bool valid, Writer& w) {
    thread_local std::vector<double> scores;
    scores.assign(size, 0.0);
    Recognition rec{scores};
    RecognizeCode code = RecognizeCode::kBadInput;
    std::int64_t cpu_ns = 0;
    if (valid) {
      const std::int64_t t0 = SteadyNs(), c0 = ThreadCpuNs();
      code = plugin_->Recognize(window, admissible, rec);
      cpu_ns = ThreadCpuNs() - c0;
      if (rec.compute_ns == 0) rec.compute_ns = SteadyNs() - t0;
    }
    w.Put(static_cast<std::int32_t>(code));
    w.Put(static_cast<std::int32_t>(rec.best));
    w.Put(rec.confidence);
    w.Put(rec.compute_ns);
    w.Put(cpu_ns);
    w.Span(std::span<const double>(scores));
  }

  static Writer Reply(std::vector<char>* out, Op op) {
    Writer w(out, op);
    w.Put(kReplied);
    return w;
  }

  std::mutex admin_mu_;  // Configure / Train / LoadModel / SaveModel, as the server serialises them
  std::shared_ptr<MonitorPlugin> plugin_;
  std::deque<TaskModel> tasks_;
};

[[noreturn]] void Serve(int fd, Served* served) {
  std::vector<char> in, out;
  for (;;) {
    Op op{};
    if (ReadFrame(fd, &op, &in, 0) != IoResult::kOk) std::_Exit(0);
    Reader r(in);
    served->Handle(op, r, out);
    if (WriteFrame(fd, out, 0) != IoResult::kOk) std::_Exit(0);
  }
}

// The namespaces the host could enter (see the top), for the Hello. Must run while the process
// has one thread (unshare(CLONE_NEWUSER) refuses a threaded one).
std::string EnterNamespaces(bool on) {
  if (!on) return "off";
  if (unshare(CLONE_NEWUSER | CLONE_NEWNET | CLONE_NEWIPC) == 0) return "user, net, ipc";
  return std::string("none: unshare: ") + std::strerror(errno);
}

void ApplyLimits(long long memory_limit_mb) {
  const rlimit no_core{0, 0};
  setrlimit(RLIMIT_CORE, &no_core);
  prctl(PR_SET_NO_NEW_PRIVS, 1, 0, 0, 0);
  if (memory_limit_mb <= 0) return;
  const auto limit = static_cast<rlim_t>(memory_limit_mb) << 20;
  if (MappedBytes() >= limit) {
    std::cerr << "pmon-plugin-host: memory limit " << memory_limit_mb
              << " MiB not applied: the process already maps " << (MappedBytes() >> 20)
              << " MiB (a sanitizer build)\n";
    return;
  }
  const rlimit as{limit, limit};
  if (setrlimit(RLIMIT_AS, &as) != 0) std::perror("pmon-plugin-host: setrlimit(RLIMIT_AS)");
}

constexpr char kUsage[] =
    "usage: pmon-plugin-host --plugin FILE --plugin-dir DIR… --fd N… --parent PID "
    "[--memory-limit-mb N] [--syscall-filter on|off] [--namespaces on|off] "
    "(started by pmon-monitor --plugin-isolation process, docs/isolation.md)\n";

int Main(int argc, char** argv) {
  if (argc == 2 && std::string_view(argv[1]) == "--version") {
    std::cout << "pmon-plugin-host " << PMON_VERSION << "\n";
    return 0;
  }
  if (argc == 2 && (std::string_view(argv[1]) == "--help" || std::string_view(argv[1]) == "-h")) {
    std::cout << kUsage;
    return 0;
  }
  Args args;
  if (!ParseArgs(argc, argv, &args)) {
    std::cerr << kUsage;
    return 2;
  }
  const std::string namespaces = EnterNamespaces(args.namespaces);  // before any thread
  // Die with the server even when every thread here is stuck in the plugin.
  std::thread([parent = args.parent] {
    for (;;) {
      if (getppid() != parent) std::_Exit(0);
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
  }).detach();

  ApplyLimits(args.memory_limit_mb);
  PluginLoader loader(args.dirs);
  absl::StatusOr<LoadedPlugin> loaded = loader.LoadFile(args.plugin);
  // Loaded (dlopen has read what it needs): from here no file, process or socket of the plugin's
  // own (syscall_filter.h).
  absl::Status ready = loaded.status();
  if (ready.ok() && args.syscall_filter) ready = InstallSyscallFilter();
  std::vector<char> hello;
  Writer w(&hello, Op::kHello);
  PutStatus(w, ready);
  w.Put(kWireVersion);
  w.Put(kMonitorApiVersion);
  w.Put(static_cast<std::uint32_t>(sizeof(Sample)));
  if (!ready.ok()) {
    WriteFrame(args.fds[0], hello, 0);
    return 3;
  }
  auto served = std::make_unique<Served>(loaded->plugin);
  PutInfo(w, loaded->info);
  bool trained = false;
  try {
    trained = loaded->plugin->trained();
  } catch (...) {
  }
  w.Put(static_cast<std::uint8_t>(trained));
  w.Str(namespaces);
  if (WriteFrame(args.fds[0], hello, 0) != IoResult::kOk) return 0;
  for (std::size_t i = 1; i < args.fds.size(); ++i) {
    std::thread([fd = args.fds[i], s = served.get()] { Serve(fd, s); }).detach();
  }
  Serve(args.fds[0], served.get());
}

}  // namespace
}  // namespace pmon::plugin_host

int main(int argc, char** argv) { return pmon::plugin_host::Main(argc, argv); }
