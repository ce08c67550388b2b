#include "pmon/plugin_host/wire.h"

#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <ctime>

namespace pmon::plugin_host {

const char* OpName(Op op) {
  switch (op) {
    case Op::kHello: return "Hello";
    case Op::kConfigure: return "Configure";
    case Op::kTrain: return "Train";
    case Op::kRecognize: return "Recognize";
    case Op::kRecognizeMany: return "RecognizeMany";
    case Op::kSaveModel: return "SaveModel";
    case Op::kLoadModel: return "LoadModel";
  }
  return "?";
}

const char* IoResultName(IoResult r) {
  switch (r) {
    case IoResult::kOk: return "ok";
    case IoResult::kEof: return "end of stream";
    case IoResult::kTimeout: return "deadline";
    case IoResult::kError: return "I/O error";
  }
  return "?";
}

std::int64_t SteadyNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

Writer::Writer(std::vector<char>* buf, Op op) : buf_(buf) {
  buf_->resize(kHeaderBytes);
  const std::uint32_t o = static_cast<std::uint32_t>(op);
  std::memcpy(buf_->data() + 4, &o, 4);
}

void Writer::Raw(const void* p, std::size_t n) {
  const std::size_t at = buf_->size();
  buf_->resize(at + n);
  if (n) std::memcpy(buf_->data() + at, p, n);
}

void Reader::Raw(void* p, std::size_t n) {
  if (!ok_ || n > data_.size() - at_) {
    ok_ = false;
    std::memset(p, 0, n);
    return;
  }
  std::memcpy(p, data_.data() + at_, n);
  at_ += n;
}

const char* Reader::Take(std::size_t n) {
  if (!ok_ || n > data_.size() - at_) {
    ok_ = false;
    return nullptr;
  }
  const char* p = data_.data() + at_;
  at_ += n;
  return p;
}

std::uint32_t Reader::Count(std::size_t element_bytes) {
  const std::uint32_t n = Get<std::uint32_t>();
  if (!ok_ || (element_bytes && n > (data_.size() - at_) / element_bytes)) {
    ok_ = false;
    return 0;
  }
  return n;
}

std::string Reader::Str() {
  const std::uint32_t n = Count(1);
  const char* p = Take(n);
  return p ? std::string(p, n) : std::string();
}

void PutStatus(Writer& w, const absl::Status& s) {
  w.Put(static_cast<std::int32_t>(s.code()));
  w.Str(std::string_view(s.message().data(), s.message().size()));
}

absl::Status GetStatus(Reader& r) {
  const auto code = static_cast<absl::StatusCode>(r.Get<std::int32_t>());
  std::string message = r.Str();
  return absl::Status(code, message);
}

void PutInfo(Writer& w, const PluginInfo& info) {
  w.Str(info.name);
  w.Str(info.version);
  w.Str(info.description);
  w.Put(info.needs);
  w.Put(static_cast<std::uint8_t>(info.needs_training));
}

PluginInfo GetInfo(Reader& r) {
  PluginInfo info;
  info.name = r.Str();
  info.version = r.Str();
  info.description = r.Str();
  info.needs = r.Get<std::uint32_t>();
  info.needs_training = r.Get<std::uint8_t>() != 0;
  return info;
}

void PutTrainReport(Writer& w, const TrainReport& report) {
  w.Put(report.seconds);
  w.Put(static_cast<std::uint32_t>(report.models.size()));
  for (const ModelTrainReport& m : report.models) {
    w.Str(m.event);
    w.Put(static_cast<std::int32_t>(m.examples));
    w.Put(static_cast<std::int32_t>(m.iterations));
    w.Put(m.final_score);
    w.Span(std::span<const double>(m.scores));
    w.Put(static_cast<std::uint8_t>(m.converged));
  }
  w.Str(report.summary);
}

TrainReport GetTrainReport(Reader& r) {
  TrainReport report;
  report.seconds = r.Get<double>();
  const std::uint32_t n = r.Count(1);
  for (std::uint32_t i = 0; i < n && r.ok(); ++i) {
    ModelTrainReport& m = report.models.emplace_back();
    m.event = r.Str();
    m.examples = r.Get<std::int32_t>();
    m.iterations = r.Get<std::int32_t>();
    m.final_score = r.Get<double>();
    r.CopyTo(&m.scores);
    m.converged = r.Get<std::uint8_t>() != 0;
  }
  report.summary = r.Str();
  return report;
}

void PutWindow(Writer& w, const EventWindow& window) {
  w.Span(window.samples);
  w.Put(static_cast<std::int32_t>(window.onset_index));
  w.Put(window.sample_rate_hz);
  const FeatureView& f = window.features;
  const bool has = f.data != nullptr && f.frames > 0 && f.dim > 0;
  w.Put(static_cast<std::int32_t>(has ? f.frames : 0));
  w.Put(static_cast<std::int32_t>(has ? f.dim : 0));
  w.Span(std::span<const double>(f.data, has ? static_cast<std::size_t>(f.frames) * f.dim : 0));
  w.Raw(window.commanded, sizeof window.commanded);
}

void GetWindow(Reader& r, WindowStorage* storage, EventWindow* out) {
  r.CopyTo(&storage->samples);
  out->samples = storage->samples;
  out->onset_index = r.Get<std::int32_t>();
  out->sample_rate_hz = r.Get<double>();
  const int frames = r.Get<std::int32_t>();
  const int dim = r.Get<std::int32_t>();
  r.CopyTo(&storage->features);
  if (frames > 0 && dim > 0 &&
      storage->features.size() == static_cast<std::size_t>(frames) * static_cast<std::size_t>(dim)) {
    out->features = FeatureView{storage->features.data(), frames, dim};
  } else {
    out->features = FeatureView{};
    if (frames != 0 || dim != 0 || !storage->features.empty()) r.Fail();
  }
  r.Raw(out->commanded, sizeof out->commanded);
}

namespace {

// Waits for `events` on fd until the deadline (0: forever). kOk when ready.
IoResult Wait(int fd, short events, std::int64_t deadline_ns) {
  pollfd p{fd, events, 0};
  for (;;) {
    timespec ts{};
    timespec* tsp = nullptr;
    if (deadline_ns > 0) {
      const std::int64_t left = deadline_ns - SteadyNs();
      if (left <= 0) return IoResult::kTimeout;
      ts.tv_sec = left / 1'000'000'000;
      ts.tv_nsec = left % 1'000'000'000;
      tsp = &ts;
    }
    const int n = ppoll(&p, 1, tsp, nullptr);
    if (n > 0) return IoResult::kOk;  // readable, writable, or hung up: the next call tells
    if (n == 0) return IoResult::kTimeout;
    if (errno != EINTR) return IoResult::kError;
  }
}

IoResult ReadAll(int fd, char* p, std::size_t n, std::int64_t deadline_ns) {
  while (n > 0) {
    const ssize_t got = ::recv(fd, p, n, MSG_DONTWAIT);
    if (got > 0) {
      p += got;
      n -= static_cast<std::size_t>(got);
      continue;
    }
    if (got == 0) return IoResult::kEof;
    if (errno == EINTR) continue;
    if (errno == ECONNRESET) return IoResult::kEof;
    if (errno != EAGAIN && errno != EWOULDBLOCK) return IoResult::kError;
    if (IoResult w = Wait(fd, POLLIN, deadline_ns); w != IoResult::kOk) return w;
  }
  return IoResult::kOk;
}

}  // namespace

IoResult WriteFrame(int fd, std::vector<char>& frame, std::int64_t deadline_ns) {
  const std::uint32_t len = static_cast<std::uint32_t>(frame.size() - kHeaderBytes);
  std::memcpy(frame.data(), &len, 4);
  const char* p = frame.data();
  std::size_t n = frame.size();
  while (n > 0) {
    const ssize_t put = ::send(fd, p, n, MSG_NOSIGNAL | MSG_DONTWAIT);
    if (put > 0) {
      p += put;
      n -= static_cast<std::size_t>(put);
      continue;
    }
    if (put < 0 && errno == EINTR) continue;
    if (put < 0 && (errno == EPIPE || errno == ECONNRESET)) return IoResult::kEof;
    if (put < 0 && errno != EAGAIN && errno != EWOULDBLOCK) return IoResult::kError;
    if (IoResult w = Wait(fd, POLLOUT, deadline_ns); w != IoResult::kOk) return w;
  }
  return IoResult::kOk;
}

IoResult ReadFrame(int fd, Op* op, std::vector<char>* payload, std::int64_t deadline_ns) {
  char header[kHeaderBytes];
  if (IoResult r = ReadAll(fd, header, kHeaderBytes, deadline_ns); r != IoResult::kOk) return r;
  std::uint32_t len = 0, o = 0;
  std::memcpy(&len, header, 4);
  std::memcpy(&o, header + 4, 4);
  if (len > kMaxFrameBytes) return IoResult::kError;
  *op = static_cast<Op>(o);
  payload->resize(len);
  return ReadAll(fd, payload->data(), len, deadline_ns);
}

}  // namespace pmon::plugin_host
