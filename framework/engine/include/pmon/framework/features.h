#pragma once
// Feature stages: turn the samples of an event window into a sequence of observation vectors
// x_0 … x_{T-1} (one row each, row-major), once per window, for every monitor to share.
//
// SpectralFeatureStage is eqs. 2–3 of Hovland & McCarragher: per window of W samples and per
// channel j, C_j(ω_i) = |log(|F(ω_i)_j| / |F(0)_j|)| at the configured frequencies; the rows are
// the channels' blocks concatenated (x_t = [C_Fx(ω_1..n), C_Fy(ω_1..n), C_Mz(ω_1..n)]).
// Its options beyond the paper (SpectralConfig::scale, level): log-spectra, the pre-trigger
// spectrum as a noise floor, and the quasi-static level and its change across the event appended
// to each frame ([spectral blocks…, level_Fx…, change_Fx…]).
// RawFeatureStage passes the samples themselves (or per-window means) for short, low-rate
// recordings such as the UCI set.
//
// Threading: a stage owns its FFTW plan and scratch buffers; Compute is not re-entrant. Use one
// stage per thread (construction is the only place that plans or allocates).

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "pmon/framework/feature_view.h"
#include "pmon/framework/signal.h"

namespace pmon {

class FeatureStage {
 public:
  virtual ~FeatureStage() = default;
  virtual std::string name() const = 0;
  // Samples Compute reads from the trigger on (the trigger is the first of them).
  virtual int samples_needed() const = 0;
  // Samples Compute reads before the trigger (the pre-trigger level and noise floor of the
  // spectral stage's options; 0 for the paper's stage). A caller passes the span from
  // trigger − samples_before(): windows must carry at least this much pre-trigger.
  virtual int samples_before() const { return 0; }
  virtual int frames() const = 0;  // T
  virtual int dim() const = 0;     // D
  // Reads samples[0 .. samples_before() + samples_needed()) — samples[samples_before()] is the
  // trigger — and writes frames()·dim() values to out (row-major).
  // Preconditions (validated at the edge, asserted here): samples.size() >= samples_before() +
  // samples_needed(), out.size() >= frames()·dim(), and the channels read are finite.
  virtual void Compute(std::span<const Sample> samples, std::span<double> out) = 0;

  FeatureMatrix Compute(std::span<const Sample> samples);
};

struct SpectralConfig {
  double sample_rate_hz = 500.0;
  int window = 64;   // W, samples per FFT window
  int windows = 4;   // T
  // Observation frequencies ω_i in Hz; each must fall on an FFT bin k·fs/W with 0 < k < W/2.
  // Empty means the paper's ten: 7.8125·(2i−1) Hz, i = 1…10 (odd bins 1…19 at 500 Hz, W = 64).
  std::vector<double> frequencies_hz;
  // Channels as indices into Sample::wrench (default Fx, Fy, Mz).
  std::vector<int> channels = {kFx, kFy, kTz};
  // Guard for |F(0)| ≈ 0 (a channel whose window mean is near zero, e.g. Fy in free space): the
  // denominator is max(|F(0)|, W·dc_floor) with dc_floor in the channel's unit (N or N·m). The
  // paper has no guard; without one the feature is log(x/0) = inf. The same floor, scaled by
  // kSpectrumFloorRatio, keeps |F(ω_i)| away from log(0).
  double dc_floor = 0.05;

  // Beyond the paper (#16; docs/features.md): what each spectral value is, whether the
  // quasi-static level is appended, and the pre-trigger samples both read.
  enum class Scale {
    kPaper,          // |log(|F(ω)| / |F(0)|)|, eq. 3
    kLog,            // log(|F(ω)| / W): the log-magnitude, in the channel's unit
    kLogOverNoise,   // log(|F(ω)| / N(ω)): N the pre-trigger spectrum (RMS over its windows)
    kLogMinusNoise,  // log(sqrt(max(|F(ω)|² − N(ω)², 0)) / W): the noise power subtracted
  };
  Scale scale = Scale::kPaper;
  bool spectrum = true;  // false: no spectral values at all (the stage "level")
  // Appends to every frame, per channel, asinh(m_t / u) and asinh((m_t − m_pre) / u): the
  // window's mean m_t (the quasi-static level) and its change from the pre-trigger mean m_pre;
  // u = level_force_unit (N) for forces, level_torque_unit (N·m) for moments (asinh: linear
  // within a unit, logarithmic beyond, so an impact does not dominate).
  bool level = false;
  // false: the change block only, no absolute level — a sensor bias (drift since the last tare)
  // moves m_t but not m_t − m_pre, so the features do not see it (docs/features.md).
  bool level_absolute = true;
  double level_force_unit = 1.0;
  double level_torque_unit = 0.05;
  // Samples before the trigger read for m_pre and N(ω): 0 = W when level or a noise scale needs
  // them. With a noise scale it must be a multiple of W (N averages its windows).
  int pre_window = 0;
};

// The paper's frequencies for a given rate and window: the odd bins 1, 3, …, 2n−1.
std::vector<double> PaperFrequencies(double sample_rate_hz, int window, int n = 10);

class SpectralFeatureStage final : public FeatureStage {
 public:
  // Validates the configuration (naming the field, value and violated constraint) and plans the
  // transform once.
  static absl::StatusOr<std::unique_ptr<SpectralFeatureStage>> Create(SpectralConfig config);
  ~SpectralFeatureStage() override;

  // "spectral", "spectral+level" or "level" ("…change" for level_absolute false); with a scale other than the paper's, "/log",
  // "/log_over_noise" or "/log_minus_noise" after "spectral".
  std::string name() const override;
  int samples_needed() const override { return config_.window * config_.windows; }
  int samples_before() const override { return config_.pre_window; }
  int frames() const override { return config_.windows; }
  int dim() const override {
    const int c = static_cast<int>(config_.channels.size());
    return (config_.spectrum ? c * static_cast<int>(bins_.size()) : 0) +
           (config_.level ? (config_.level_absolute ? 2 : 1) * c : 0);
  }
  void Compute(std::span<const Sample> samples, std::span<double> out) override;
  using FeatureStage::Compute;

  const SpectralConfig& config() const { return config_; }
  const std::vector<int>& bins() const { return bins_; }

 private:
  explicit SpectralFeatureStage(SpectralConfig config, std::vector<int> bins);
  SpectralConfig config_;
  std::vector<int> bins_;
  struct Fftw;
  std::unique_ptr<Fftw> fftw_;
  std::vector<double> pre_mean_, noise_;  // per channel; channels × bins (scratch, sized once)
};

struct RawConfig {
  enum class Mode { kSamples, kWindowMeans };
  Mode mode = Mode::kSamples;
  // kSamples: frames = number of samples used, each row the channels' values at one sample.
  // kWindowMeans: frames = windows of `window` samples, each row the channels' means.
  int frames = 15;
  int window = 1;
  std::vector<int> channels = {kFx, kFy, kFz, kTx, kTy, kTz};
};

class RawFeatureStage final : public FeatureStage {
 public:
  static absl::StatusOr<std::unique_ptr<RawFeatureStage>> Create(RawConfig config);
  std::string name() const override { return "raw"; }
  int samples_needed() const override;
  int frames() const override { return config_.frames; }
  int dim() const override { return static_cast<int>(config_.channels.size()); }
  void Compute(std::span<const Sample> samples, std::span<double> out) override;
  using FeatureStage::Compute;

 private:
  explicit RawFeatureStage(RawConfig config) : config_(std::move(config)) {}
  RawConfig config_;
};

// A stage from a JSON object (pmon.v1.FeatureConfig, docs/config.md), e.g.
// {"type":"spectral","window":64,"windows":4} or {"type":"spectral","window_s":0.128} or
// {"type":"raw","mode":"samples","frames":15,"channels":["fx","fy","fz","tx","ty","tz"]}.
// Unknown keys and bad values are INVALID_ARGUMENT naming the key. Implemented over the typed
// path (config.h MakeFeatureStage(const v1::FeatureConfig&, rate)).
absl::StatusOr<std::unique_ptr<FeatureStage>> MakeFeatureStage(std::string_view json,
                                                               double sample_rate_hz);

// "fx" … "tz" (also "mz" for tz) → axis index; -1 if unknown.
int AxisFromName(std::string_view name);
const char* AxisName(int axis);

}  // namespace pmon
