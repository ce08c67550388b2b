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
    : config_(std::move(config)), bins_(std::move(bins)), fftw_(std::make_unique<Fftw>()) {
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

void SpectralFeatureStage::Compute(std::span<const Sample> samples, std::span<double> out) {
  const int w = config_.window;
  const int nb = static_cast<int>(bins_.size());
  assert(static_cast<int>(samples.size()) >= samples_needed());
  assert(static_cast<int>(out.size()) >= frames() * dim());
  const double dc_floor = w * config_.dc_floor;
  const double spectrum_floor = dc_floor * kSpectrumFloorRatio;
  for (int t = 0; t < config_.windows; ++t) {
    double* row = out.data() + static_cast<std::ptrdiff_t>(t) * dim();
    for (std::size_t c = 0; c < config_.channels.size(); ++c) {
      const int axis = config_.channels[c];
      for (int i = 0; i < w; ++i) fftw_->in[i] = samples[t * w + i].wrench[axis];
      fftw_execute(fftw_->plan);
      const double dc = std::max(std::abs(fftw_->out[0][0]), dc_floor);
      for (int b = 0; b < nb; ++b) {
        const fftw_complex& z = fftw_->out[bins_[b]];
        const double mag = std::max(std::hypot(z[0], z[1]), spectrum_floor);
        row[c * nb + b] = std::abs(std::log(mag / dc));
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
