#include "stream_client.h"

#include <google/protobuf/text_format.h>
#include <sys/resource.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <sstream>

#include "pmon/eval/uci.h"
#include "pmon/framework/sensor_batch.h"

namespace pmon::bench {
namespace fs = std::filesystem;
namespace v1 = pmon::v1;
using Clock = std::chrono::steady_clock;

std::int64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch())
      .count();
}

double ProcessCpuSeconds(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string s((std::istreambuf_iterator<char>(in)), {});
  if (s.rfind(')') == std::string::npos) return 0;
  std::istringstream is(s.substr(s.rfind(')') + 2));
  std::string field;
  unsigned long long utime = 0, stime = 0;
  for (int i = 3; i <= 15; ++i) {
    is >> field;
    if (i == 14) utime = std::stoull(field);
    if (i == 15) stime = std::stoull(field);
  }
  return static_cast<double>(utime + stime) / sysconf(_SC_CLK_TCK);
}

double SelfCpuSeconds() {
  rusage u;
  getrusage(RUSAGE_SELF, &u);
  return u.ru_utime.tv_sec + u.ru_utime.tv_usec * 1e-6 + u.ru_stime.tv_sec +
         u.ru_stime.tv_usec * 1e-6;
}

ProcStatus ReadProcStatus(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string key;
  ProcStatus p;
  while (in >> key) {
    double v = 0;
    if (key == "VmRSS:" && in >> v) p.rss_mib = v / 1024;
    if (key == "VmHWM:" && in >> v) p.hwm_mib = v / 1024;
    if (key == "Threads:" && in >> v) p.threads = static_cast<int>(v);
  }
  return p;
}

int ChildProcessCount(pid_t pid) {
  int n = 0;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator("/proc", ec)) {
    const std::string name = e.path().filename().string();
    if (name.empty() || name.find_first_not_of("0123456789") != std::string::npos) continue;
    std::ifstream in(e.path() / "stat");
    std::string s((std::istreambuf_iterator<char>(in)), {});
    const std::size_t close = s.rfind(')');
    if (close == std::string::npos) continue;
    std::istringstream is(s.substr(close + 2));
    std::string state;
    long ppid = 0;
    if (is >> state >> ppid && ppid == pid) ++n;
  }
  return n;
}

void AppendRecord(const pmon::Dataset& d, Recorded& rec) {
  for (const auto& ex : d.examples) {
    rec.labels.push_back(ex.event());
    for (const pmon::Sample& s : pmon::ToSamples(ex.samples())) rec.values.push_back(s.wrench);
  }
}

absl::StatusOr<UciSetup> WriteUciSetup(const std::string& uci_file, double rate_hz, bool spectral,
                                       int holdoff, const fs::path& dir) {
  // Recorded UCI windows through eval's importer (parsed, checksummed, de-duplicated); the
  // server gets the classification task of that file.
  auto uci = pmon::eval::ImportUci(uci_file);
  if (!uci.ok()) return uci.status();
  auto task = pmon::eval::ClassificationTask(uci->dataset.header);
  if (!task.ok()) return task.status();
  UciSetup out;
  AppendRecord(uci->dataset, out.rec);
  out.initial_state = task->state(task->initial_state()).name();
  out.task = dir / "task.textproto";
  out.train = dir / "lp1.pmds";
  std::string task_text;
  google::protobuf::TextFormat::PrintToString(task->proto(), &task_text);
  std::ofstream(out.task) << task_text;
  const std::int64_t period_ns = std::llround(1e9 / rate_hz);
  pmon::Dataset& d = out.training;
  d.header = uci->dataset.header;
  d.header.set_sample_rate_hz(rate_hz);
  d.header.set_source(uci->dataset.header.source() + " (re-stamped)");
  const Recorded& rec = out.rec;
  for (std::size_t i = 0; i < rec.labels.size(); ++i) {
    auto& ex = d.examples.emplace_back();
    ex.set_event(rec.labels[i]);
    ex.set_id("lp1-" + std::to_string(i));
    // Raw: the example's own 15 samples. Spectral: the 256 samples of the looped stream from
    // the example's start (for cost only: the label does not describe the later samples).
    const int len = spectral ? 256 : 15;
    for (int t = 0; t < len; ++t) {
      pmon::Sample s;
      s.stamp_ns = (t + 1) * period_ns;
      for (int a = 0; a < 6; ++a) s.wrench[a] = rec.values[(i * 15 + t) % rec.values.size()][a];
      pmon::AppendSamples({&s, 1}, ex.mutable_samples());
    }
  }
  if (absl::Status s = pmon::WriteDataset(out.train, d); !s.ok()) return s;
  std::ostringstream detector;
  detector.precision(17);
  detector << R"({"delta_t_s":)" << 1.0 / rate_hz << R"(,"delta_f":)" << 20 * rate_hz
           << R"(,"holdoff_samples":)" << holdoff << "}";
  out.detector_json = detector.str();
  return out;
}

absl::StatusOr<pmon::service::ClientSecurity> AddThrowawayTls(
    const fs::path& dir, std::vector<std::string>* server_argv) {
  auto sec = pmon::service::WriteThrowawaySecurity(dir);
  if (!sec.ok()) return sec.status();
  server_argv->insert(server_argv->end(),
                      {"--tls-cert", sec->cert.string(), "--tls-key", sec->key.string(),
                       "--auth-tokens", sec->tokens.string()});
  return sec->Client(pmon::service::Role::kOperate);
}

grpc::Status TrainFromPath(v1::MonitorService::Stub* stub, const std::string& plugin,
                           const std::string& path, std::chrono::seconds deadline) {
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + deadline);
  auto t = stub->Train(&ctx);
  v1::TrainRequest req;
  req.mutable_start()->set_plugin(plugin);
  req.mutable_start()->set_dataset_path(path);
  t->Write(req);
  t->WritesDone();
  v1::TrainProgress p;
  while (t->Read(&p)) {
  }
  return t->Finish();
}

StreamClient::StreamClient(v1::MonitorService::Stub* stub, const StreamShared* shared,
                           std::size_t offset, std::size_t max_batches,
                           std::chrono::seconds deadline, std::string reset_state)
    : shared_(shared),
      offset_(offset),
      reset_state_(std::move(reset_state)),
      send_ns_(max_batches, 0) {
  state_req_.mutable_state()->set_state(reset_state_);
  ctx_.set_deadline(std::chrono::system_clock::now() + deadline);
  stub->async()->Monitor(&ctx_, this);
  StartRead(&resp_);
  StartCall();
}

void StreamClient::SendNext() {
  std::lock_guard<std::mutex> l(mu_);
  if (writing_ || done_writing_) {
    ++late_;
    return;
  }
  const std::size_t n = shared_->data->values.size();
  v1::SensorBatch* b = req_.mutable_batch();
  b->Clear();
  for (int i = 0; i < shared_->batch; ++i) {
    const std::int64_t k = next_ + i;
    const auto& v = shared_->data->values[(offset_ + k) % n];
    b->add_stamp_ns((k + 1) * shared_->period_ns);
    b->add_fx(v[0]);
    b->add_fy(v[1]);
    b->add_fz(v[2]);
    b->add_tx(v[3]);
    b->add_ty(v[4]);
    b->add_tz(v[5]);
  }
  const std::size_t batch_index = next_ / shared_->batch;
  if (batch_index < send_ns_.size()) send_ns_[batch_index] = NowNs();
  next_ += shared_->batch;
  writing_ = true;
  if (reset_due_) {
    reset_due_ = false;
    batch_after_state_ = true;
    StartWrite(&state_req_);
  } else {
    StartWrite(&req_);
  }
}

void StreamClient::CloseWrites() {
  std::unique_lock<std::mutex> l(mu_);
  cv_.wait_for(l, std::chrono::seconds(5), [&] { return !writing_; });
  done_writing_ = true;
  if (!writing_) StartWritesDone();
}

void StreamClient::OnWriteDone(bool ok) {
  std::lock_guard<std::mutex> l(mu_);
  if (batch_after_state_ && ok) {
    batch_after_state_ = false;
    StartWrite(&req_);
    return;
  }
  batch_after_state_ = false;
  writing_ = false;
  // CloseWrites gave up waiting for this write: half-close now.
  if (done_writing_) StartWritesDone();
  cv_.notify_all();
}

void StreamClient::OnReadDone(bool ok) {
  if (!ok) return;
  const std::int64_t now = NowNs();
  {
    std::lock_guard<std::mutex> l(mu_);
    if (resp_.has_event()) {
      ++events_;
      by_event_[resp_.event().event_id()].trigger_stamp_ns = resp_.event().trigger_stamp_ns();
    } else if (resp_.has_verdict()) {
      const v1::Verdict& v = resp_.verdict();
      ++verdicts_;
      reset_due_ = !reset_state_.empty();
      auto it = by_event_.find(v.event_id());
      if (it == by_event_.end()) {
        ++orphan_verdicts_;
      } else {
        ++it->second.verdicts;
        max_window_after_trigger_ns_ = std::max(
            max_window_after_trigger_ns_, v.window_end_stamp_ns() - it->second.trigger_stamp_ns);
      }
      for (const auto& m : v.monitors()) {
        if (m.code() != "ok") {
          ++degraded_verdicts_;
          break;
        }
      }
      const std::int64_t last = v.window_end_stamp_ns() / shared_->period_ns - 1;
      const std::size_t batch_index = static_cast<std::size_t>(last / shared_->batch);
      if (batch_index < send_ns_.size() && send_ns_[batch_index] > 0) {
        latencies_.push_back(now - send_ns_[batch_index]);
        received_ns_.push_back(now);
      }
      if (!v.error().empty()) ++errors_;
    }
  }
  StartRead(&resp_);
}

void StreamClient::OnDone(const grpc::Status& s) {
  std::lock_guard<std::mutex> l(mu_);
  status_ = s;
  finished_ = true;
  cv_.notify_all();
}

bool StreamClient::WaitDone(std::chrono::seconds timeout) {
  std::unique_lock<std::mutex> l(mu_);
  return cv_.wait_for(l, timeout, [&] { return finished_; });
}

}  // namespace pmon::bench
