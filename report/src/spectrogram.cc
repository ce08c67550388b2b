#include <fftw3.h>

#include <cmath>
#include <mutex>

#include "pmon/report/plot.h"

namespace pmon::report {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDbFloor = 1e-6;  // added to |X|/W before the log: silence maps to −120 dB

// FFTW's planner is one per process and not thread-safe by default; the framework's feature
// stages plan too. fftw_make_planner_thread_safe (libfftw3_threads) serialises every planner call
// in the process, whoever makes it.
void MakePlannerThreadSafe() {
  static std::once_flag once;
  std::call_once(once, [] { fftw_make_planner_thread_safe(); });
}

}  // namespace

HeatPanel Spectrogram(std::span<const double> x, double rate_hz, int window, int hop, double t0_s) {
  HeatPanel h;
  h.xlabel = "time (s)";
  h.ylabel = "frequency (Hz)";
  h.zlabel = "magnitude (dB)";
  if (window < 4 || hop < 1 || x.size() < static_cast<std::size_t>(window)) return h;
  const int bins = window / 2 + 1;
  const int frames = static_cast<int>((x.size() - window) / hop) + 1;
  // The periodic Hann window: its DFT vanishes beyond bin 1, so a sinusoid on bin k reads exactly
  // A/4 in |X_k|/W, with no leakage into bins k ± 2 and beyond.
  std::vector<double> w(window);
  for (int i = 0; i < window; ++i) w[i] = 0.5 - 0.5 * std::cos(2 * kPi * i / window);
  h.z.assign(bins, std::vector<double>(frames));
  MakePlannerThreadSafe();
  double* in = fftw_alloc_real(window);
  fftw_complex* out = fftw_alloc_complex(bins);
  fftw_plan plan = fftw_plan_dft_r2c_1d(window, in, out, FFTW_ESTIMATE);
  for (int f = 0; f < frames; ++f) {
    double mean = 0;
    for (int i = 0; i < window; ++i) mean += x[f * hop + i];
    mean /= window;
    for (int i = 0; i < window; ++i) in[i] = (x[f * hop + i] - mean) * w[i];
    fftw_execute(plan);
    for (int k = 0; k < bins; ++k) {
      h.z[k][f] = 20 * std::log10(std::hypot(out[k][0], out[k][1]) / window + kDbFloor);
    }
  }
  fftw_destroy_plan(plan);
  fftw_free(out);
  fftw_free(in);
  h.x0 = t0_s + (window / 2.0 - hop / 2.0) / rate_hz;
  h.x1 = h.x0 + frames * hop / rate_hz;
  h.y0 = 0;
  h.y1 = rate_hz / 2;
  return h;
}

}  // namespace pmon::report
