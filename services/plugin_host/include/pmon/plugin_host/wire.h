#pragma once
// The wire between the monitor server's PluginProxy (services/monitor/src/plugin_proxy.h) and
// pmon-plugin-host (this folder): one home for the framing and for the encoding of every call of
// the MonitorPlugin interface (monitor_plugin.h), used by both ends. docs/isolation.md has the
// why; bench/plugin_ipc_bench measures it.
//
// Transport: a connected AF_UNIX SOCK_STREAM socket per channel (a socketpair made before the
// host is spawned; the host sees its ends as fds 3, 4, …). One request, one reply, in order, per
// channel; several channels let Recognize run on several threads at once.
//
// Frame: u32 payload bytes, u32 op, then the payload. Little-endian host order throughout: both
// ends are the same build (the Hello checks the wire version, the monitor API version and
// sizeof(Sample)), which is also why samples and features cross as raw arrays.
//
//   op         request                                   reply
//   ---------- ----------------------------------------- -------------------------------------
//   kHello     (sent by the host once loaded, unasked)   status, wire/api version, sizeof(Sample),
//                                                        PluginInfo, trained, namespaces (text)
//   kConfigure json, task (pmon.v1.Task bytes)           status, trained
//   kTrain     n, n × (event, window)                    status, [TrainReport], trained
//   kRecognize window, admissible[], out size            code, best, confidence, compute_ns,
//                                                        cpu_ns (the host thread's), log_scores[]
//   kRecognizeMany window, k, k × (admissible[], out size) k, k × (the kRecognize reply after its
//              (window_prefetch.h: one window, the       u8): each set scored as by kRecognize,
//              belief's states)                          in order
//   kSaveModel —                                         status, [bytes]
//   kLoadModel bytes                                     status, trained
// Every reply but the Hello starts with a u8: kReplied, then the reply above; or what the plugin
// threw instead — kThrew and its what(), or kThrewOther — which the proxy throws again, so the
// server's GuardedMonitor sees the same throw as in process.
// A window: samples[] (raw Sample), onset_index, sample_rate_hz, features (frames, dim,
// frames·dim doubles), commanded[3]. A status: i32 absl code, message.
//
// Errors: a Reader that runs past its data turns !ok() and every later read yields zero, so a
// decoder checks ok() once at the end. I/O returns kEof when the peer is gone (the host crashed),
// kTimeout at the deadline, kError otherwise (errno in the message).
//
// Allocation: Writer appends to a caller's vector and Reader reads a caller's span; reused across
// calls they allocate only while growing (the proxy's Recognize path, once warm, allocates
// nothing). Threading: none inside; one caller per fd at a time.
//
//   std::vector<char> buf;
//   Writer w(&buf, Op::kRecognize);
//   PutWindow(w, window);
//   w.Span(admissible);
//   IoResult r = WriteFrame(fd, buf, deadline_ns);

#include <cstdint>
#include <cstring>
#include <span>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "absl/status/status.h"
#include "pmon/framework/monitor_plugin.h"

namespace pmon::plugin_host {

inline constexpr std::uint32_t kWireVersion = 3;  // 2: kRecognizeMany; 3: Hello's namespaces
// Largest frame either end accepts (a training set of a few thousand windows fits easily).
inline constexpr std::uint32_t kMaxFrameBytes = 1u << 30;
inline constexpr std::size_t kHeaderBytes = 8;

enum class Op : std::uint32_t {
  kHello = 1,
  kConfigure = 2,
  kTrain = 3,
  kRecognize = 4,
  kSaveModel = 5,
  kLoadModel = 6,
  kRecognizeMany = 7,
};
// Most admissible sets one kRecognizeMany carries (a task's states).
inline constexpr std::uint32_t kMaxRecognizeSets = 1024;
const char* OpName(Op op);

inline constexpr std::uint8_t kReplied = 0;
inline constexpr std::uint8_t kThrew = 1;       // + what()
inline constexpr std::uint8_t kThrewOther = 2;  // not a std::exception

// Appends to *buf, which starts with a frame header for `op` (length filled by WriteFrame).
class Writer {
 public:
  Writer(std::vector<char>* buf, Op op);
  template <typename T>
  void Put(T v) {
    static_assert(std::is_trivially_copyable_v<T>);
    Raw(&v, sizeof v);
  }
  template <typename T>
  void Span(std::span<const T> v) {  // u32 count, then the raw elements
    static_assert(std::is_trivially_copyable_v<T>);
    Put(static_cast<std::uint32_t>(v.size()));
    Raw(v.data(), v.size() * sizeof(T));
  }
  void Str(std::string_view s) { Span(std::span<const char>(s.data(), s.size())); }
  void Raw(const void* p, std::size_t n);

 private:
  std::vector<char>* buf_;
};

class Reader {
 public:
  explicit Reader(std::span<const char> data) : data_(data) {}
  template <typename T>
  T Get() {
    static_assert(std::is_trivially_copyable_v<T>);
    T v{};
    Raw(&v, sizeof v);
    return v;
  }
  // A u32 count and that many raw elements, as a view into the data (nullptr on error). `T`'s
  // alignment is not guaranteed in the buffer: copy out with CopyTo, never dereference.
  std::uint32_t Count(std::size_t element_bytes);
  const char* Take(std::size_t n);
  std::string Str();
  template <typename T>
  void CopyTo(std::vector<T>* out) {
    const std::uint32_t n = Count(sizeof(T));
    out->resize(n);
    if (n) Raw(out->data(), n * sizeof(T));
  }
  void Raw(void* p, std::size_t n);
  void Fail() { ok_ = false; }  // the data read was inconsistent
  bool ok() const { return ok_; }
  bool done() const { return ok_ && at_ == data_.size(); }

 private:
  std::span<const char> data_;
  std::size_t at_ = 0;
  bool ok_ = true;
};

void PutStatus(Writer& w, const absl::Status& s);
absl::Status GetStatus(Reader& r);

void PutInfo(Writer& w, const PluginInfo& info);
PluginInfo GetInfo(Reader& r);

void PutTrainReport(Writer& w, const TrainReport& report);
TrainReport GetTrainReport(Reader& r);

// Writes a window. Features with data == nullptr cross as 0 × 0.
void PutWindow(Writer& w, const EventWindow& window);
// Decodes a window into storage the caller keeps alive while `*out` is used.
struct WindowStorage {
  std::vector<Sample> samples;
  std::vector<double> features;
};
void GetWindow(Reader& r, WindowStorage* storage, EventWindow* out);

enum class IoResult { kOk, kEof, kTimeout, kError };
const char* IoResultName(IoResult r);

// `frame` as built by a Writer (its header's length is filled in here). `deadline_ns` on the
// steady clock (SteadyNs), 0 for none; the fd may be blocking or not.
IoResult WriteFrame(int fd, std::vector<char>& frame, std::int64_t deadline_ns);
// Reads one frame: its op and its payload into *payload (resized). A frame over kMaxFrameBytes is
// kError.
IoResult ReadFrame(int fd, Op* op, std::vector<char>* payload, std::int64_t deadline_ns);

std::int64_t SteadyNs();

}  // namespace pmon::plugin_host
