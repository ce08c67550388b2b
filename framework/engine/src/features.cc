#include "pmon/framework/features.h"

#include <fftw3.h>

#include <cassert>
#include <cmath>
#include <mutex>

#include "pmon/framework/status.h"

namespace pmon {
namespace {

// FFTW's planner is not thread-safe; execution of a made plan is.
std::mutex& PlannerMutex() {
  static std::mutex m;
  return m;
}

// |F(ω)| is floored at this fraction of the DC floor so that a bin with no energy at all gives a
// large but finite feature (|log(1e-6)| ≈ 13.8) instead of inf.
constexpr double kSpectrumFloorRatio = 1e-6;

// log_minus_noise: a bin whose power is all noise keeps this fraction of the noise magnitude
// rather than 0 (log(0)); a tenth (−20 dB) is below what the subtraction can resolve anyway.
constexpr double kNoiseRemainder = 0.1;

// A frequency is "on" bin k when it is within this fraction of a bin width of k·fs/W.
constexpr double kBinTolerance = 1e-6;

}  // namespace

FeatureMatrix FeatureStage::Compute(std::span<const Sample> samples) {
  FeatureMatrix m(frames(), dim());
  Compute(samples, m.values);
  return m;
}

std::vector<double> PaperFrequencies(double sample_rate_hz, int window, int n) {
  std::vector<double> f;
  const double bin_hz = sample_rate_hz / window;
  for (int i = 1; i <= n; ++i) f.push_back(bin_hz * (2 * i - 1));
  return f;
}

struct SpectralFeatureStage::Fftw {
  double* in = nullptr;
  fftw_complex* out = nullptr;
  fftw_plan plan = nullptr;
  ~Fftw() {
    std::lock_guard lock(PlannerMutex());
    if (plan) fftw_destroy_plan(plan);
    fftw_free(in);
    fftw_free(out);
  }
};

SpectralFeatureStage::SpectralFeatureStage(SpectralConfig config, std::vector<int> bins)
    : config_(std::move(config)),
      bins_(std::move(bins)),
      fftw_(std::make_unique<Fftw>()),
      pre_mean_(config_.channels.size(), 0.0),
      noise_(config_.channels.size() * bins_.size(), 0.0) {
  const int w = config_.window;
  std::lock_guard lock(PlannerMutex());
  fftw_->in = fftw_alloc_real(w);
  fftw_->out = fftw_alloc_complex(w / 2 + 1);
  // FFTW_ESTIMATE: the plan (and so every rounding) is the same on every run and machine, which
  // keeps datasets, models and tests reproducible; for W = 64 a measured plan gains nothing.
  fftw_->plan = fftw_plan_dft_r2c_1d(w, fftw_->in, fftw_->out, FFTW_ESTIMATE);
}

SpectralFeatureStage::~SpectralFeatureStage() = default;

absl::StatusOr<std::unique_ptr<SpectralFeatureStage>> SpectralFeatureStage::Create(
    SpectralConfig config) {
  if (!(config.sample_rate_hz > 0) || !std::isfinite(config.sample_rate_hz)) {
    return InvalidField("spectral.sample_rate_hz", config.sample_rate_hz, "sample_rate_hz > 0");
  }
  if (config.window < 4 || config.window > (1 << 16)) {
    return InvalidField("spectral.window", config.window, "4 <= window <= 65536");
  }
  if (config.windows < 1 || config.windows > 1024) {
    return InvalidField("spectral.windows", config.windows, "1 <= windows <= 1024");
  }
  if (config.channels.empty()) {
    return InvalidField("spectral.channels", "[]", "at least one channel");
  }
  for (int c : config.channels) {
    if (c < 0 || c >= kWrenchAxes) {
      return InvalidField("spectral.channels", c, "each channel in 0..5 (fx fy fz tx ty tz)");
    }
  }
  if (!(config.dc_floor > 0) || !std::isfinite(config.dc_floor)) {
    return InvalidField("spectral.dc_floor", config.dc_floor, "dc_floor > 0");
  }
  if (!(config.level_force_unit > 0) || !std::isfinite(config.level_force_unit)) {
    return InvalidField("spectral.level_force_unit", config.level_force_unit, "> 0");
  }
  if (!(config.level_torque_unit > 0) || !std::isfinite(config.level_torque_unit)) {
    return InvalidField("spectral.level_torque_unit", config.level_torque_unit, "> 0");
  }
  if (!config.level && !config.level_absolute) {
    return InvalidField("spectral.level_absolute", "false", "only with the level block");
  }
  if (!config.spectrum && !config.level) {
    return InvalidField("spectral.level", "false", "the stage \"level\" computes the level");
  }
  const bool noise_scale =
      config.spectrum && (config.scale == SpectralConfig::Scale::kLogOverNoise ||
                          config.scale == SpectralConfig::Scale::kLogMinusNoise);
  if (config.pre_window < 0 || config.pre_window > (1 << 20)) {
    return InvalidField("spectral.pre_window", config.pre_window, "0 <= pre_window <= 1048576");
  }
  if (config.pre_window == 0 && (noise_scale || config.level)) config.pre_window = config.window;
  if (noise_scale && config.pre_window % config.window != 0) {
    return InvalidField(
        "spectral.pre_window", config.pre_window,
        "a multiple of window (" + std::to_string(config.window) + ") with a noise scale");
  }
  if (!noise_scale && !config.level) config.pre_window = 0;
  if (config.frequencies_hz.empty()) {
    const int n = std::min(10, (config.window / 2 - 1 + 1) / 2);
    config.frequencies_hz = PaperFrequencies(config.sample_rate_hz, config.window, n);
  }
  const double bin_hz = config.sample_rate_hz / config.window;
  std::vector<int> bins;
  for (double f : config.frequencies_hz) {
    const double k = f / bin_hz;
    const long kr = std::lround(k);
    if (std::abs(k - static_cast<double>(kr)) > kBinTolerance || kr <= 0 ||
        kr >= config.window / 2) {
      std::ostringstream c;
      c << "each frequency on an FFT bin k*" << bin_hz << " Hz with 0 < k < " << config.window / 2;
      return InvalidField("spectral.frequencies_hz", f, c.str());
    }
    bins.push_back(static_cast<int>(kr));
  }
  return std::unique_ptr<SpectralFeatureStage>(
      new SpectralFeatureStage(std::move(config), std::move(bins)));
}

std::string SpectralFeatureStage::name() const {
  const char* level = config_.level_absolute ? "level" : "change";
  if (!config_.spectrum) return level;
  std::string n = "spectral";
  switch (config_.scale) {
    case SpectralConfig::Scale::kPaper:
      break;
    case SpectralConfig::Scale::kLog:
      n += "/log";
      break;
    case SpectralConfig::Scale::kLogOverNoise:
      n += "/log_over_noise";
      break;
    case SpectralConfig::Scale::kLogMinusNoise:
      n += "/log_minus_noise";
      break;
  }
  return config_.level ? n + "+" + level : n;
}

void SpectralFeatureStage::Compute(std::span<const Sample> samples, std::span<double> out) {
  using Scale = SpectralConfig::Scale;
  const int w = config_.window;
  const int nb = static_cast<int>(bins_.size());
  const int nc = static_cast<int>(config_.channels.size());
  const int pre = config_.pre_window;
  assert(static_cast<int>(samples.size()) >= pre + samples_needed());
  assert(static_cast<int>(out.size()) >= frames() * dim());
  const double dc_floor = w * config_.dc_floor;
  const double spectrum_floor = dc_floor * kSpectrumFloorRatio;
  const bool noise = config_.spectrum && (config_.scale == Scale::kLogOverNoise ||
                                          config_.scale == Scale::kLogMinusNoise);
  auto transform = [&](int first, int axis) {
    for (int i = 0; i < w; ++i) fftw_->in[i] = samples[first + i].wrench[axis];
    fftw_execute(fftw_->plan);
  };
  auto magnitude = [&](int b) {
    const fftw_complex& z = fftw_->out[bins_[b]];
    return std::hypot(z[0], z[1]);
  };
  // The pre-trigger mean and spectrum (RMS of |F| over the pre-trigger windows).
  for (int c = 0; c < nc && pre > 0; ++c) {
    const int axis = config_.channels[c];
    double sum = 0;
    for (int i = 0; i < pre; ++i) sum += samples[i].wrench[axis];
    pre_mean_[c] = sum / pre;
    if (!noise) continue;
    double* n = noise_.data() + static_cast<std::ptrdiff_t>(c) * nb;
    std::fill(n, n + nb, 0.0);
    const int k = pre / w;
    for (int j = 0; j < k; ++j) {
      transform(j * w, axis);
      for (int b = 0; b < nb; ++b) n[b] += magnitude(b) * magnitude(b) / k;
    }
    for (int b = 0; b < nb; ++b) n[b] = std::sqrt(n[b]);
  }
  const int spectral_dim = config_.spectrum ? nc * nb : 0;
  for (int t = 0; t < config_.windows; ++t) {
    double* row = out.data() + static_cast<std::ptrdiff_t>(t) * dim();
    for (int c = 0; c < nc; ++c) {
      const int axis = config_.channels[c];
      transform(pre + t * w, axis);
      if (config_.level) {
        const double u = axis < 3 ? config_.level_force_unit : config_.level_torque_unit;
        const double mean = fftw_->out[0][0] / w;
        const double change = std::asinh((mean - pre_mean_[c]) / u);
        if (config_.level_absolute) {
          row[spectral_dim + c] = std::asinh(mean / u);
          row[spectral_dim + nc + c] = change;
        } else {
          row[spectral_dim + c] = change;
        }
      }
      if (!config_.spectrum) continue;
      const double dc = std::max(std::abs(fftw_->out[0][0]), dc_floor);
      for (int b = 0; b < nb; ++b) {
        const double m = magnitude(b);
        double v = 0;
        switch (config_.scale) {
          case Scale::kPaper:
            v = std::abs(std::log(std::max(m, spectrum_floor) / dc));
            break;
          case Scale::kLog:
            v = std::log(std::max(m, spectrum_floor) / w);
            break;
          case Scale::kLogOverNoise:
            v = std::log(std::max(m, spectrum_floor) /
                         std::max(noise_[c * nb + b], spectrum_floor));
            break;
          case Scale::kLogMinusNoise: {
            const double n = noise_[c * nb + b];
            const double floor = std::max(kNoiseRemainder * n, spectrum_floor);
            v = std::log(std::max(std::sqrt(std::max(m * m - n * n, 0.0)), floor) / w);
            break;
          }
        }
        row[c * nb + b] = v;
      }
    }
  }
}

absl::StatusOr<std::unique_ptr<RawFeatureStage>> RawFeatureStage::Create(RawConfig config) {
  if (config.frames < 1 || config.frames > 100000) {
    return InvalidField("raw.frames", config.frames, "1 <= frames <= 100000");
  }
  if (config.window < 1) return InvalidField("raw.window", config.window, "window >= 1");
  if (config.channels.empty()) return InvalidField("raw.channels", "[]", "at least one channel");
  for (int c : config.channels) {
    if (c < 0 || c >= kWrenchAxes) {
      return InvalidField("raw.channels", c, "each channel in 0..5 (fx fy fz tx ty tz)");
    }
  }
  return std::unique_ptr<RawFeatureStage>(new RawFeatureStage(std::move(config)));
}

int RawFeatureStage::samples_needed() const {
  return config_.mode == RawConfig::Mode::kSamples ? config_.frames
                                                   : config_.frames * config_.window;
}

void RawFeatureStage::Compute(std::span<const Sample> samples, std::span<double> out) {
  assert(static_cast<int>(samples.size()) >= samples_needed());
  const int d = dim();
  const int step = config_.mode == RawConfig::Mode::kSamples ? 1 : config_.window;
  for (int t = 0; t < config_.frames; ++t) {
    for (int c = 0; c < d; ++c) {
      double sum = 0;
      for (int i = 0; i < step; ++i) sum += samples[t * step + i].wrench[config_.channels[c]];
      out[t * d + c] = sum / step;
    }
  }
}

int AxisFromName(std::string_view name) {
  static constexpr const char* kNames[] = {"fx", "fy", "fz", "tx", "ty", "tz"};
  for (int i = 0; i < kWrenchAxes; ++i) {
    if (name == kNames[i]) return i;
  }
  if (name == "mx") return kTx;
  if (name == "my") return kTy;
  if (name == "mz") return kTz;
  return -1;
}

const char* AxisName(int axis) {
  static constexpr const char* kNames[] = {"fx", "fy", "fz", "tx", "ty", "tz"};
  return axis >= 0 && axis < kWrenchAxes ? kNames[axis] : "?";
}

}  // namespace pmon
