#include "pmon/report/plot.h"

#include <gtest/gtest.h>

#include <cmath>

namespace pmon::report {
namespace {

int Count(const std::string& s, const std::string& what) {
  int n = 0;
  for (auto p = s.find(what); p != std::string::npos; p = s.find(what, p + 1)) ++n;
  return n;
}

Series Points(const std::string& label, double x, double y) {
  Series s;
  s.label = label;
  s.x = {x};
  s.y = {y};
  s.markers = true;
  s.line = false;
  return s;
}

TEST(PlotTest, LinePanelHasOnePathPerSeriesMarkersAndLegend) {
  LinePanel p;
  p.title = "forces";
  p.series.push_back({"Fx", {0, 1, 2}, {0, 1, 0}});
  Series m{"Fy", {0, 1, 2}, {1, 2, 3}};
  m.markers = true;
  p.series.push_back(m);
  p.vlines.push_back({1.0, "event"});
  p.hlines.push_back({2.5, "threshold"});
  Figure f;
  f.panels.push_back(p);
  const std::string svg = RenderSvg(f);
  EXPECT_EQ(svg.rfind("<svg", 0), 0u);
  EXPECT_EQ(Count(svg, "<path"), 2);
  EXPECT_EQ(Count(svg, "<circle"), 3 + 1);  // 3 markers + the legend's marker
  EXPECT_NE(svg.find(">Fx<"), std::string::npos);
  EXPECT_NE(svg.find(">threshold<"), std::string::npos);
  EXPECT_NE(svg.find(">event<"), std::string::npos);
}

TEST(PlotTest, NanBreaksTheLine) {
  LinePanel p;
  p.series.push_back({"a", {0, 1, 2, 3}, {0, 1, std::nan(""), 2}});
  Figure f;
  f.panels.push_back(p);
  const std::string svg = RenderSvg(f);
  const auto d = svg.find("d=\"", svg.find("<path"));
  const std::string path = svg.substr(d, svg.find('"', d + 3) - d);
  EXPECT_EQ(Count(path, "M"), 2);  // two pieces
}

TEST(PlotTest, SpectrogramOfASineHasItsPeakAtTheSineFrequency) {
  const double rate = 500, f0 = 125;  // bin 16 of a 64-point frame
  std::vector<double> x(1000);
  for (std::size_t i = 0; i < x.size(); ++i) x[i] = std::sin(2 * M_PI * f0 * i / rate);
  const HeatPanel h = Spectrogram(x, rate, 64, 16);
  ASSERT_EQ(h.z.size(), 33u);
  ASSERT_EQ(h.z[0].size(), (1000u - 64) / 16 + 1);
  int best = 0;
  for (int k = 0; k < 33; ++k)
    if (h.z[k][10] > h.z[best][10]) best = k;
  EXPECT_EQ(best, 16);
  EXPECT_DOUBLE_EQ(h.y1, 250.0);
  Figure f;
  f.panels.push_back(h);
  EXPECT_GT(Count(RenderSvg(f), "<rect"), 33 * 10);
}

// The FFTW spectrogram against the analytic spectrum of an on-bin sinusoid and against a direct
// O(N²) DFT of the same windowed frames. With the periodic Hann window w_i = ½ − ½cos(2πi/N),
// A·sin(2πki/N) has |X_k| = A·Σw/2 = A·N/4 exactly and |X_j| = 0 for |j − k| ≥ 2, so |X_k|/N reads
// 20·log10(A/4) dB and the far bins read the floor, −120 dB.
TEST(PlotTest, FftwSpectrogramMatchesTheAnalyticSpectrumOfASinusoid) {
  constexpr double kRate = 500, kAmplitude = 3.0;
  constexpr int kN = 64, kBin = 10, kHop = 16;
  constexpr double kDbTolerance = 1e-9;  // double rounding of a 64-point FFT, in dB near 0 dB
  std::vector<double> x(640);
  for (std::size_t i = 0; i < x.size(); ++i)
    x[i] = 0.7 + kAmplitude * std::sin(2 * M_PI * kBin * static_cast<double>(i) / kN);
  const HeatPanel h = Spectrogram(x, kRate, kN, kHop, 1.5);
  ASSERT_EQ(h.z.size(), static_cast<std::size_t>(kN / 2 + 1));
  const int frames = (640 - kN) / kHop + 1;
  ASSERT_EQ(h.z[0].size(), static_cast<std::size_t>(frames));
  for (int f = 0; f < frames; ++f) {
    EXPECT_NEAR(h.z[kBin][f], 20 * std::log10(kAmplitude / 4 + 1e-6), kDbTolerance) << f;
    EXPECT_LT(h.z[kBin + 3][f], -100) << f;
    EXPECT_LT(h.z[0][f], -100) << f;  // the frame mean (0.7) is removed
    // Direct DFT of the frame (mean removed, periodic Hann).
    double mean = 0;
    for (int i = 0; i < kN; ++i) mean += x[f * kHop + i];
    mean /= kN;
    for (int k = 0; k <= kN / 2; ++k) {
      double re = 0, im = 0;
      for (int i = 0; i < kN; ++i) {
        const double v = (x[f * kHop + i] - mean) * (0.5 - 0.5 * std::cos(2 * M_PI * i / kN));
        re += v * std::cos(2 * M_PI * k * i / kN);
        im -= v * std::sin(2 * M_PI * k * i / kN);
      }
      EXPECT_NEAR(h.z[k][f], 20 * std::log10(std::hypot(re, im) / kN + 1e-6), 1e-6) << k;
    }
  }
  EXPECT_DOUBLE_EQ(h.x0, 1.5 + (kN / 2.0 - kHop / 2.0) / kRate);
  EXPECT_DOUBLE_EQ(h.x1, h.x0 + frames * kHop / kRate);
}

TEST(PlotTest, LogAxisTicksAreValuesAndPointsAreLabelledWithoutOverlap) {
  LinePanel p;
  p.log_x = true;
  for (const char* name : {"product", "calibrated_product", "majority", "all three"}) {
    p.series.push_back(Points(name, 170, 100));
    p.series.back().point_labels = {name};
  }
  p.series.push_back(Points("hmm", 6.6, 99.4));
  Figure f;
  f.panels.push_back(p);
  const std::string svg = RenderSvg(f);
  EXPECT_NE(svg.find(">10<"), std::string::npos);
  EXPECT_NE(svg.find(">100<"), std::string::npos);
  EXPECT_EQ(svg.find(">2.0<"), std::string::npos);  // no exponent labels
  // Every point label is drawn once beside the legend's entry; the four labels of one point
  // cannot all sit next to it, so some get leader lines.
  EXPECT_EQ(Count(svg, ">calibrated_product<"), 2);
  EXPECT_GE(Count(svg, "stroke=\"#999\" stroke-width=\"0.7\""), 1);
  // The legend is as wide as its longest label: the plot area ends before it.
  const auto frame = svg.find("<rect x=\"72.00\"");
  ASSERT_NE(frame, std::string::npos);
  const auto w = svg.find("width=\"", frame) + 7;
  const double plot_w = std::stod(svg.substr(w));
  EXPECT_LT(72 + plot_w + 12 + 37 + 18 * 0.56 * 11, 900.0 + 1e-9);
}

TEST(PlotTest, SmallMultiplesShareRowsAndHeatMapsNameTheirCells) {
  Figure f;
  f.columns = 5;
  f.width = 1000;
  for (int e = 0; e < 10; ++e) {
    LinePanel p;
    p.title = "e" + std::to_string(e + 1);
    p.series.push_back({"", {1, 2}, {50, 100}});
    p.height = 150;
    f.panels.push_back(p);
  }
  HeatPanel h;
  h.z = {{1, 0}, {0, 2}};
  h.x_categories = {"e1", "none"};
  h.y_categories = {"e1", "e2"};
  h.annotate = true;
  h.span = 5;
  h.height = 300;
  f.panels.push_back(h);
  const std::string svg = RenderSvg(f);
  // Two rows of 150 px, then the heat map: 6 + 150 + 150 + 300 + 6.
  EXPECT_NE(svg.find("height=\"612.00\""), std::string::npos);
  EXPECT_NE(svg.find(">e10<"), std::string::npos);
  EXPECT_NE(svg.find(">none<"), std::string::npos);
  EXPECT_NE(svg.find(">2<"), std::string::npos);  // the annotated cell
}

}  // namespace
}  // namespace pmon::report
