#pragma once
// Signal types: one timestamped sample of the wrist F/T sensor, with the workpiece's optional planar
// pose and twist, and a fixed-capacity ring buffer that checks the stamps as samples arrive.
//
// Units are SI: force in N, torque in N·m, position in m, angle in rad, velocities in m/s and rad/s.
// Timestamps are int64 nanoseconds on the sensor's clock. A missing axis or an unmeasured pose is
// NaN, never a silent zero (ros2_control's force_torque_sensor habit).

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <span>
#include <string>
#include <vector>

namespace pmon {

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Indices of the six wrench axes, in the order every pmon array uses.
enum Axis : int { kFx = 0, kFy = 1, kFz = 2, kTx = 3, kTy = 4, kTz = 5 };
inline constexpr int kWrenchAxes = 6;

// Indices of the planar motion channels (pose x, y, theta; twist vx, vy, wz), task frame.
enum MotionAxis : int { kPx = 0, kPy = 1, kPtheta = 2, kVx = 3, kVy = 4, kWz = 5 };
inline constexpr int kMotionAxes = 6;

// The wrench axes the planar method uses: Fx, Fy and Mz (= Tz).
inline constexpr std::array<int, 3> kPlanarAxes = {kFx, kFy, kTz};

struct Sample {
  std::int64_t stamp_ns = 0;
  std::array<double, kWrenchAxes> wrench = {kNaN, kNaN, kNaN, kNaN, kNaN, kNaN};
  std::array<double, kMotionAxes> motion = {kNaN, kNaN, kNaN, kNaN, kNaN, kNaN};

  bool has_motion() const { return !std::isnan(motion[kPx]); }
};

// A recorded stretch of one sensor stream.
struct SignalRecord {
  std::string frame_id;
  double sample_rate_hz = 0.0;
  std::vector<Sample> samples;
};

// What a ring buffer made of a pushed sample.
enum class PushResult {
  kOk,          // stamp one nominal period after the previous (within tolerance)
  kGap,         // accepted, but one or more samples are missing before it (see last_gap())
  kDuplicate,   // same stamp as the previous sample: rejected
  kOutOfOrder,  // stamp earlier than the previous sample: rejected
};

const char* PushResultName(PushResult r);

// Fixed-capacity ring of the most recent samples. Allocates once, at construction; Push never
// allocates. Not thread-safe: one writer, and readers on the same thread.
class SampleRing {
 public:
  // `nominal_period_ns` > 0 is the sensor period; a stamp more than `gap_tolerance` periods past
  // the previous one counts as a gap (1.5: a sample that is half a period late is still on time).
  SampleRing(std::size_t capacity, std::int64_t nominal_period_ns, double gap_tolerance = 1.5);

  PushResult Push(const Sample& s);

  std::size_t size() const { return size_; }
  std::size_t capacity() const { return buffer_.size(); }
  // i = 0 is the oldest sample still held, size()-1 the newest.
  const Sample& at(std::size_t i) const { return buffer_[(head_ + i) % buffer_.size()]; }
  const Sample& back() const { return at(size_ - 1); }
  // Copies the newest `out.size()` samples, oldest first. Returns false if fewer are held.
  bool CopyLatest(std::span<Sample> out) const;
  void Clear();

  // Counters since construction or Clear().
  std::int64_t pushed() const { return pushed_; }
  std::int64_t gaps() const { return gaps_; }
  std::int64_t missing_samples() const { return missing_; }
  std::int64_t duplicates() const { return duplicates_; }
  std::int64_t out_of_order() const { return out_of_order_; }
  // Samples missing before the last kGap push.
  std::int64_t last_gap() const { return last_gap_; }

 private:
  std::vector<Sample> buffer_;
  std::size_t head_ = 0;
  std::size_t size_ = 0;
  std::int64_t period_ns_;
  double gap_tolerance_;
  std::int64_t pushed_ = 0, gaps_ = 0, missing_ = 0, duplicates_ = 0, out_of_order_ = 0,
               last_gap_ = 0;
};

}  // namespace pmon
