#include "pmon/framework/event_detector.h"

#include <cmath>

#include "pmon/framework/options.h"
#include "pmon/framework/status.h"
#include "pmon/v1/config.pb.h"

namespace pmon {

namespace {

constexpr int kNormSlot = kWrenchAxes;  // the ring of the force norm

// The struct as its message, for the rule table (channels must already be in 0…5).
v1::DetectorConfig DetectorToMessage(const DetectorConfig& c) {
  v1::DetectorConfig m;
  m.set_sample_rate_hz(c.sample_rate_hz);
  m.set_delta_t_s(c.delta_t_s);
  m.set_delta_f(c.delta_f);
  m.set_holdoff_samples(c.holdoff_samples);
  m.set_pretrigger_samples(c.pretrigger_samples);
  m.set_channel_x(static_cast<v1::WrenchAxis::Name>(c.channel_x));  // checked before
  m.set_channel_y(static_cast<v1::WrenchAxis::Name>(c.channel_y));
  m.set_force_norm(c.force_norm);
  m.set_motion_blank_samples(c.motion_blank_samples);
  m.set_rearm_below(c.rearm_below);
  return m;
}

// ‖(fx, fy, fz)‖ over the axes present; NaN when none is.
double ForceNorm(const Sample& s) {
  double sum = 0;
  bool any = false;
  for (int a : {kFx, kFy, kFz}) {
    if (std::isnan(s.wrench[a])) continue;
    sum += s.wrench[a] * s.wrench[a];
    any = true;
  }
  return any ? std::sqrt(sum) : std::nan("");
}

}  // namespace

absl::Status ValidateDetectorConfig(const DetectorConfig& c) {
  static const OptionTable rules = {
      PMON_OPTION_GT(sample_rate_hz, 0),
      PMON_OPTION_GT(delta_t_s, 0),
      PMON_OPTION_GT(delta_f, 0),
      PMON_OPTION_GE(holdoff_samples, 0),
      PMON_OPTION_GE(pretrigger_samples, 0),
      PMON_OPTION_GE(motion_blank_samples, 0),
  };
  // The axes first, as code: an out-of-range enum number does not survive into the message.
  if (c.channel_x < 0 || c.channel_x >= kWrenchAxes) {
    return InvalidOption("detector", "channel_x", std::to_string(c.channel_x),
                         "0 <= channel_x <= 5");
  }
  if (c.channel_y < 0 || c.channel_y >= kWrenchAxes) {
    return InvalidOption("detector", "channel_y", std::to_string(c.channel_y),
                         "0 <= channel_y <= 5");
  }
  PMON_RETURN_IF_ERROR(CheckOptions(DetectorToMessage(c), "detector", rules));
  for (std::size_t i = 0; i < c.delta_f_by_state.size(); ++i) {
    const auto& t = c.delta_f_by_state[i];
    if (!(t.delta_f > 0)) {
      return InvalidField("detector.delta_f_by_state." + t.state, t.delta_f, "delta_f > 0");
    }
    for (int ch : {t.channel_x, t.channel_y}) {
      if (ch < -1 || ch >= kWrenchAxes) {
        return InvalidField("detector.channels_by_state." + t.state, ch, "an axis 0…5");
      }
      if (ch >= 0 && c.force_norm) {
        return InvalidField("detector.channels_by_state." + t.state, ch,
                            "no per-state channels with force_norm");
      }
    }
    for (std::size_t j = 0; j < i; ++j) {
      if (c.delta_f_by_state[j].state == t.state) {
        return InvalidField("detector.delta_f_by_state", t.state, "each state at most once");
      }
    }
  }
  if (c.delta_t_s * c.sample_rate_hz < 0.5) {
    return InvalidField("detector.delta_t_s", c.delta_t_s, "delta_t_s >= half a sample period");
  }
  return absl::OkStatus();
}

EventDetector::EventDetector(const DetectorConfig& config)
    : config_(config),
      lag_(std::max(1, static_cast<int>(std::lround(config.delta_t_s * config.sample_rate_hz)))),
      threshold2_(config.delta_f * config.delta_f),
      cx_(config.force_norm ? kNormSlot : config.channel_x),
      cy_(config.force_norm ? kNormSlot : config.channel_y),
      hist_(static_cast<std::size_t>(kWrenchAxes + 1) * lag_) {}

void EventDetector::Reset() {
  count_ = 0;
  holdoff_until_ = -1;
  blank_until_ = 0;
  armed_ = true;
  last_h2_ = 0.0;
  SetContactState("");
}

void EventDetector::SetContactState(std::string_view state) {
  double df = config_.delta_f;
  int cx = config_.force_norm ? kNormSlot : config_.channel_x;
  int cy = config_.force_norm ? kNormSlot : config_.channel_y;
  for (const auto& t : config_.delta_f_by_state) {
    if (t.state != state) continue;
    df = t.delta_f;
    if (t.channel_x >= 0) cx = t.channel_x;
    if (t.channel_y >= 0) cy = t.channel_y;
  }
  threshold2_ = df * df;
  cx_ = cx;
  cy_ = cy;
}

std::optional<Trigger> EventDetector::Push(const Sample& s) {
  // With force_norm, y is the same value as x and its H is not added (below).
  const double norm = config_.force_norm ? ForceNorm(s) : 0.0;
  const double fx = cx_ == kNormSlot ? norm : s.wrench[cx_];
  const double fy = cy_ == kNormSlot ? norm : s.wrench[cy_];
  if (std::isnan(fx) || std::isnan(fy)) return std::nullopt;
  const std::int64_t i = count_++;
  const std::size_t slot = static_cast<std::size_t>(i % lag_);
  const auto ring = [&](int a) -> double& {
    return hist_[static_cast<std::size_t>(a) * static_cast<std::size_t>(lag_) + slot];
  };
  std::optional<Trigger> trigger;
  if (i >= lag_) {
    // The sample ΔT ago sits in the slot this sample is about to overwrite.
    const double dt = static_cast<double>(lag_) / config_.sample_rate_hz;
    const double hx = (fx - ring(cx_)) / dt;
    const double hy = config_.force_norm ? 0.0 : (fy - ring(cy_)) / dt;
    last_h2_ = hx * hx + hy * hy;
    if (last_h2_ < threshold2_) armed_ = true;
    if (last_h2_ >= threshold2_ && i > holdoff_until_ && i >= blank_until_ &&
        (armed_ || !config_.rearm_below)) {
      trigger = Trigger{i, s.stamp_ns, last_h2_};
      holdoff_until_ = i + config_.holdoff_samples;
      armed_ = false;
    }
  }
  for (int a = 0; a < kWrenchAxes; ++a) ring(a) = s.wrench[a];
  ring(kNormSlot) = norm;
  return trigger;
}

absl::StatusOr<DetectorCalibration> CalibrateDetector(std::span<const Sample> sliding,
                                                      const DetectorConfig& config,
                                                      double k_sigma) {
  PMON_RETURN_IF_ERROR(ValidateDetectorConfig(config));
  if (!(k_sigma > 0)) return InvalidField("k_sigma", k_sigma, "k_sigma > 0");
  DetectorConfig c = config;
  c.delta_f = 1e300;  // never trigger while measuring
  EventDetector d(c);
  // Welford's running mean and variance: one pass, stable.
  DetectorCalibration cal;
  double mean = 0, m2 = 0;
  std::int64_t n = 0;
  for (const Sample& s : sliding) {
    const bool nan = c.force_norm ? std::isnan(ForceNorm(s))
                                  : std::isnan(s.wrench[c.channel_x]) || std::isnan(s.wrench[c.channel_y]);
    if (nan) continue;
    d.Push(s);
    if (++n <= d.lag_samples()) continue;  // no H until ΔT of history exists
    const double h2 = d.last_h2();
    const std::int64_t k = n - d.lag_samples();
    const double delta = h2 - mean;
    mean += delta / static_cast<double>(k);
    m2 += delta * (h2 - mean);
    cal.max_h2 = std::max(cal.max_h2, h2);
    cal.samples = k;
  }
  if (cal.samples < 2) {
    return absl::InvalidArgumentError(
        "sliding record too short: need more than delta_t_s of samples (" +
        std::to_string(d.lag_samples() + 2) + "), got " + std::to_string(sliding.size()));
  }
  cal.mean_h2 = mean;
  cal.sigma_h2 = std::sqrt(m2 / static_cast<double>(cal.samples - 1));
  cal.delta_f2 = cal.mean_h2 + k_sigma * cal.sigma_h2;
  cal.delta_f = std::sqrt(cal.delta_f2);
  return cal;
}

}  // namespace pmon
