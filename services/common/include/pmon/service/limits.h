#pragma once
// Concurrency caps at a service's edge: how many calls of one kind may be open at once, in all
// or per client. A call takes a Slot before it does any work and gives it back when the Slot goes
// (RAII); beyond the cap it is refused with RESOURCE_EXHAUSTED naming the limit and the flag that
// sets it, so a client can tell a policy from a failure. Used for the scorbot's sensor-stream
// subscribers and the monitor's per-client calls (docs/bad-input.md lists the messages).
//
// "Client" is whatever key the caller passes: the services use the peer of the call
// (grpc::ServerContext::peer(), one per connection), so a client that opens many channels is many
// clients — a cap on what one connection can hold, not an identity (that comes with tokens).
//
// Threading: every method may be called from any thread (one mutex). Allocation: a map node per
// distinct key while it has calls open.
//
//   service::CallLimit streams("sensor streams", "--max-sensor-streams", 32);
//   PMON_ASSIGN_OR_RETURN(service::CallLimit::Slot slot, streams.Acquire());
//   …  // the stream; the slot is released on every return path

#include <cstddef>
#include <map>
#include <mutex>
#include <string>
#include <string_view>

#include "absl/status/statusor.h"

namespace pmon::service {

class CallLimit {
 public:
  // `what` names the calls ("sensor streams"), `flag` the option that sets `max` (>= 1).
  CallLimit(std::string what, std::string flag, int max);
  CallLimit(const CallLimit&) = delete;
  CallLimit& operator=(const CallLimit&) = delete;

  class Slot {
   public:
    Slot(Slot&& other) noexcept : limit_(other.limit_), key_(std::move(other.key_)) {
      other.limit_ = nullptr;
    }
    Slot& operator=(Slot&&) = delete;
    ~Slot();

   private:
    friend class CallLimit;
    Slot(CallLimit* limit, std::string key) : limit_(limit), key_(std::move(key)) {}
    CallLimit* limit_;
    std::string key_;
  };

  // A slot for `client` ("" when the cap is over all calls), or RESOURCE_EXHAUSTED:
  // "<max> <what> already open[ for this client] (<flag> = <max>)".
  absl::StatusOr<Slot> Acquire(std::string_view client = {});

  int max() const { return max_; }
  int open(std::string_view client = {}) const;  // calls holding a slot of `client`

 private:
  void Release(const std::string& key);

  const std::string what_, flag_;
  const int max_;
  mutable std::mutex mu_;
  std::map<std::string, int, std::less<>> open_;
};

}  // namespace pmon::service
