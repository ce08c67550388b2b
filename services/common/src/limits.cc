#include "pmon/service/limits.h"

#include "absl/status/status.h"

namespace pmon::service {

CallLimit::CallLimit(std::string what, std::string flag, int max)
    : what_(std::move(what)), flag_(std::move(flag)), max_(max < 1 ? 1 : max) {}

CallLimit::Slot::~Slot() {
  if (limit_ != nullptr) limit_->Release(key_);
}

absl::StatusOr<CallLimit::Slot> CallLimit::Acquire(std::string_view client) {
  std::lock_guard lock(mu_);
  auto it = open_.find(client);
  if (it == open_.end()) it = open_.emplace(std::string(client), 0).first;
  if (it->second >= max_) {
    return absl::ResourceExhaustedError(std::to_string(max_) + " " + what_ + " already open" +
                                        (client.empty() ? "" : " for this client") + " (" +
                                        flag_ + " = " + std::to_string(max_) + ")");
  }
  ++it->second;
  return Slot(this, it->first);
}

int CallLimit::open(std::string_view client) const {
  std::lock_guard lock(mu_);
  auto it = open_.find(client);
  return it == open_.end() ? 0 : it->second;
}

void CallLimit::Release(const std::string& key) {
  std::lock_guard lock(mu_);
  auto it = open_.find(key);
  if (it != open_.end() && --it->second == 0) open_.erase(it);
}

}  // namespace pmon::service
