#pragma once
// A small plotting library for pmon's reports: figures of panels written as standalone SVG (no
// dependencies beyond the standard library; the spectrogram uses FFTW). A panel is either a line
// plot (several series, optional markers with per-point labels, vertical event lines, horizontal
// reference lines, a legend) or a heat map (a spectrogram or a confusion matrix, with a colour bar
// and optionally named rows and columns). Panels are laid out in a grid of `Figure::columns`
// columns, so 25 per-event curves become small multiples instead of 25 lines in one panel.
//
// Axes get ticks from ticks.h: linear axes at 1, 2, 5 × 10^k; log axes at the values themselves
// (1, 10, 100 — never the exponents). Legends are sized to their longest label and broken into
// columns when they are taller than the panel. Point labels are placed so that they do not overlap
// each other (a label pushed away from its marker gets a leader line).
//
// Units are whatever the caller's data are in; labels say so. Rendering is pure (no global state),
// so it is thread-safe; it allocates the output string.
//
//   report::LinePanel p{"accuracy", "compute per verdict (µs)", "accuracy (%)"};
//   p.log_x = true;
//   p.series.push_back({.label = "hmm", .x = {6.6}, .y = {100}, .markers = true, .line = false,
//                       .point_labels = {"hmm"}});
//   report::Figure f{.title = "trade-off", .panels = {p}};
//   absl::Status s = report::WriteSvg("out/tradeoff.svg", f);

#include <cmath>
#include <filesystem>
#include <span>
#include <string>
#include <variant>
#include <vector>

#include "absl/status/status.h"

namespace pmon::report {

enum class Marker { kCircle, kSquare, kTriangle, kDiamond };

struct Series {
  std::string label;
  std::vector<double> x, y;  // equal length; NaN y values break the line
  std::string color;         // CSS colour; empty: the palette's next colour
  double width = 1.2;        // stroke width, px
  bool markers = false;      // draw a marker at every point
  bool line = true;          // draw the polyline
  Marker marker = Marker::kCircle;
  // Text beside each marker (empty entries: none); placed so that labels do not overlap.
  std::vector<std::string> point_labels = {};
};

struct VLine {
  double x = 0;
  std::string label;
  std::string color = "#444";
  bool dashed = true;
};

struct HLine {
  double y = 0;
  std::string label;
  std::string color = "#c00";
  bool dashed = true;
};

constexpr double kAuto = NAN;  // an axis limit taken from the data

struct LinePanel {
  std::string title, xlabel, ylabel;
  std::vector<Series> series;
  std::vector<VLine> vlines;
  std::vector<HLine> hlines;
  bool log_y = false;  // log10 axes (non-positive values are dropped), ticks at the values
  bool log_x = false;
  double y_min = kAuto, y_max = kAuto;  // fixed y range (small multiples share one)
  double x_pad = 0;                     // fraction of the x range added on each side
  bool legend = true;                   // a legend of the labelled series and lines
  int span = 1;                         // grid columns this panel occupies
  double height = 0;                    // px; 0: the figure's panel_height
};

// z[row][col]: rows run along y (row 0 at y0), columns along x (col 0 at x0); cells are uniform.
struct HeatPanel {
  std::string title, xlabel, ylabel, zlabel;
  std::vector<std::vector<double>> z;
  double x0 = 0, x1 = 1, y0 = 0, y1 = 1;
  double zmin = 0, zmax = 0;  // colour range; zmin == zmax: the data's range
  std::vector<VLine> vlines;
  // Names of the columns / rows (one per cell, e.g. event names of a confusion matrix), written at
  // the cell centres instead of numeric ticks.
  std::vector<std::string> x_categories, y_categories;
  bool annotate = false;  // write each non-zero cell's value in it
  int span = 1;
  double height = 0;
};

using Panel = std::variant<LinePanel, HeatPanel>;

struct Figure {
  std::string title;
  double width = 900;         // px
  double panel_height = 230;  // px per panel (unless the panel sets its own height)
  std::vector<Panel> panels;  // left to right, top to bottom, `columns` per row
  int columns = 1;
};

std::string RenderSvg(const Figure& figure);
// Writes RenderSvg(figure) to `path` (creating its folder). Errors name the path.
absl::Status WriteSvg(const std::filesystem::path& path, const Figure& figure);

// The palette colour i (cycled).
std::string PaletteColor(int i);

// Short-time spectrum of `x` sampled at `rate_hz`: periodic-Hann-windowed frames (frame mean
// removed) of `window` samples every `hop` samples, magnitude in dB (20·log10(|X|/window + 1e-6)),
// so a sinusoid of amplitude A on a bin reads 20·log10(A/4)), as a heat map with time (s, frame
// centre, offset by t0_s) along x and frequency (Hz, 0 … rate/2) along y. One FFTW r2c plan per
// call (FFTW_ESTIMATE, the planner made thread-safe once per process); O(frames · W log W).
HeatPanel Spectrogram(std::span<const double> x, double rate_hz, int window, int hop,
                      double t0_s = 0.0);

}  // namespace pmon::report
