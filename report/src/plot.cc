#include "pmon/report/plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <sstream>

#include "pmon/report/ticks.h"

namespace pmon::report {
namespace {

constexpr double kLeft = 72, kTop = 28, kBottom = 42;  // panel margins, px
constexpr double kRightBare = 18;                      // right margin without a legend or bar
constexpr double kColourBar = 110;                     // right margin of a heat map
constexpr double kFigureTitle = 30;                    // px above the first panel
constexpr double kLegendRow = 17;                      // px per legend entry
constexpr double kLegendSwatch = 37;                   // swatch + gap before the text, px
// Helvetica's mean advance is about 0.56 em; labels are sized from it (SVG has no text metrics).
constexpr double kEm = 0.56;
constexpr double kPointFont = 10, kLegendFont = 11, kCategoryFont = 9;

std::string Esc(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '<')
      o += "&lt;";
    else if (c == '>')
      o += "&gt;";
    else if (c == '&')
      o += "&amp;";
    else if (c == '"')
      o += "&quot;";
    else
      o += c;
  }
  return o;
}

std::string Num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.2f", v);
  return b;
}

// Characters as a reader counts them (UTF-8 continuation bytes are not characters).
int Chars(const std::string& s) {
  return static_cast<int>(std::count_if(s.begin(), s.end(), [](char c) {
    return (static_cast<unsigned char>(c) & 0xC0) != 0x80;
  }));
}

double TextWidth(const std::string& s, double font) { return Chars(s) * kEm * font; }

struct Box {
  double x, y, w, h;
  bool Overlaps(const Box& o) const {
    return x < o.x + o.w && o.x < x + w && y < o.y + o.h && o.y < y + h;
  }
  bool Inside(const Box& o) const {
    return x >= o.x && y >= o.y && x + w <= o.x + o.w && y + h <= o.y + o.h;
  }
};

struct Scale {
  double lo, hi, a, b;  // data [lo, hi] (log10 of it on a log axis) → pixel [a, b]
  bool log = false;
  double T(double v) const { return log ? (v > 0 ? std::log10(v) : NAN) : v; }
  double operator()(double v) const { return a + (T(v) - lo) / (hi - lo) * (b - a); }
};

std::vector<Tick> AxisTicks(const Scale& s, int n) {
  if (!s.log) return LinearTicks(s.lo, s.hi, n);
  return LogTicks(std::pow(10.0, s.lo), std::pow(10.0, s.hi));
}

// The labelled entries of a line panel's legend.
struct LegendEntry {
  std::string label, color;
  bool markers, dashed;
  Marker marker;
};

// `first_color`: the palette index of the panel's first series without a colour.
std::vector<LegendEntry> Legend(const LinePanel& p, int first_color = 0) {
  std::vector<LegendEntry> e;
  if (!p.legend) return e;
  int ci = first_color;
  for (const auto& s : p.series) {
    const std::string color = s.color.empty() ? PaletteColor(ci++) : s.color;
    if (!s.label.empty()) e.push_back({s.label, color, s.markers, false, s.marker});
  }
  for (const auto& h : p.hlines) {
    if (!h.label.empty()) e.push_back({h.label, h.color, false, true, Marker::kCircle});
  }
  return e;
}

struct Margins {
  double left = kLeft, right = kRightBare, top = kTop, bottom = kBottom;
  int legend_columns = 0;
  double legend_column_width = 0;
};

Margins MarginsOf(const LinePanel& p, double outer_h) {
  Margins m;
  const auto e = Legend(p);
  if (e.empty()) return m;
  double w = 0;
  for (const auto& x : e) w = std::max(w, TextWidth(x.label, kLegendFont));
  m.legend_column_width = kLegendSwatch + w + 10;
  const int per_column =
      std::max(1, static_cast<int>((outer_h - m.top - m.bottom - 6) / kLegendRow));
  m.legend_columns = (static_cast<int>(e.size()) + per_column - 1) / per_column;
  m.right = 12 + m.legend_columns * m.legend_column_width;
  return m;
}

Margins MarginsOf(const HeatPanel& p, double) {
  Margins m;
  m.right = kColourBar;
  double wx = 0, wy = 0;
  for (const auto& c : p.x_categories) wx = std::max(wx, TextWidth(c, kCategoryFont));
  for (const auto& c : p.y_categories) wy = std::max(wy, TextWidth(c, kCategoryFont));
  if (!p.x_categories.empty()) m.bottom = 30 + wx;  // names written vertically
  if (!p.y_categories.empty()) m.left = std::max(kLeft, 30 + wy);
  return m;
}

void Frame(std::ostringstream& o, const Box& box) {
  o << "<rect x=\"" << Num(box.x) << "\" y=\"" << Num(box.y) << "\" width=\"" << Num(box.w)
    << "\" height=\"" << Num(box.h) << "\" fill=\"white\" stroke=\"#222\" stroke-width=\"1\"/>\n";
}

void Labels(std::ostringstream& o, const Box& box, const Margins& m, const std::string& title,
            const std::string& xl, const std::string& yl) {
  o << "<text x=\"" << Num(box.x) << "\" y=\"" << Num(box.y - 8)
    << "\" font-size=\"13\" font-weight=\"bold\">" << Esc(title) << "</text>\n"
    << "<text x=\"" << Num(box.x + box.w / 2) << "\" y=\"" << Num(box.y + box.h + m.bottom - 10)
    << "\" text-anchor=\"middle\" font-size=\"12\">" << Esc(xl) << "</text>\n"
    << "<text transform=\"translate(" << Num(box.x - m.left + 18) << "," << Num(box.y + box.h / 2)
    << ") rotate(-90)\" text-anchor=\"middle\" font-size=\"12\">" << Esc(yl) << "</text>\n";
}

// Grid lines and tick labels; minor ticks (no label) are short marks on the frame.
void Ticks(std::ostringstream& o, const Box& box, const Scale& sx, const Scale& sy) {
  for (const Tick& t : AxisTicks(sx, std::max(3, static_cast<int>(box.w / 90)))) {
    const double px = sx(t.value);
    if (!(px >= box.x - 0.5 && px <= box.x + box.w + 0.5)) continue;
    if (t.label.empty()) {
      o << "<line x1=\"" << Num(px) << "\" y1=\"" << Num(box.y + box.h) << "\" x2=\"" << Num(px)
        << "\" y2=\"" << Num(box.y + box.h - 4) << "\" stroke=\"#888\"/>\n";
      continue;
    }
    o << "<line x1=\"" << Num(px) << "\" y1=\"" << Num(box.y) << "\" x2=\"" << Num(px)
      << "\" y2=\"" << Num(box.y + box.h) << "\" stroke=\"#e4e4e4\"/>\n"
      << "<text x=\"" << Num(px) << "\" y=\"" << Num(box.y + box.h + 14)
      << "\" text-anchor=\"middle\" font-size=\"11\">" << Esc(t.label) << "</text>\n";
  }
  for (const Tick& t : AxisTicks(sy, std::max(2, static_cast<int>(box.h / 45)))) {
    const double py = sy(t.value);
    if (!(py >= box.y - 0.5 && py <= box.y + box.h + 0.5)) continue;
    if (t.label.empty()) {
      o << "<line x1=\"" << Num(box.x) << "\" y1=\"" << Num(py) << "\" x2=\"" << Num(box.x + 4)
        << "\" y2=\"" << Num(py) << "\" stroke=\"#888\"/>\n";
      continue;
    }
    o << "<line x1=\"" << Num(box.x) << "\" y1=\"" << Num(py) << "\" x2=\"" << Num(box.x + box.w)
      << "\" y2=\"" << Num(py) << "\" stroke=\"#e4e4e4\"/>\n"
      << "<text x=\"" << Num(box.x - 5) << "\" y=\"" << Num(py + 4)
      << "\" text-anchor=\"end\" font-size=\"11\">" << Esc(t.label) << "</text>\n";
  }
}

void VLines(std::ostringstream& o, const Box& box, const Scale& sx,
            const std::vector<VLine>& lines) {
  for (const auto& v : lines) {
    const double px = sx(v.x);
    if (!(px >= box.x && px <= box.x + box.w)) continue;
    o << "<line x1=\"" << Num(px) << "\" y1=\"" << Num(box.y) << "\" x2=\"" << Num(px) << "\" y2=\""
      << Num(box.y + box.h) << "\" stroke=\"" << v.color << "\" stroke-width=\"1.2\""
      << (v.dashed ? " stroke-dasharray=\"5,3\"" : "") << "/>\n";
    if (!v.label.empty()) {
      // Right of the line, or left of it where the label would leave the frame.
      const bool left = px + 3 + TextWidth(v.label, 11) > box.x + box.w;
      o << "<text x=\"" << Num(left ? px - 3 : px + 3) << "\" y=\"" << Num(box.y + 12)
        << "\"" << (left ? " text-anchor=\"end\"" : "") << " font-size=\"11\" fill=\""
        << v.color << "\">" << Esc(v.label) << "</text>\n";
    }
  }
}

void DrawMarker(std::ostringstream& o, Marker m, double x, double y, double r,
                const std::string& color) {
  switch (m) {
    case Marker::kCircle:
      o << "<circle cx=\"" << Num(x) << "\" cy=\"" << Num(y) << "\" r=\"" << Num(r) << "\" fill=\""
        << color << "\"/>\n";
      return;
    case Marker::kSquare:
      o << "<rect x=\"" << Num(x - r) << "\" y=\"" << Num(y - r) << "\" width=\"" << Num(2 * r)
        << "\" height=\"" << Num(2 * r) << "\" fill=\"" << color << "\"/>\n";
      return;
    case Marker::kTriangle:
      o << "<polygon points=\"" << Num(x) << "," << Num(y - 1.2 * r) << " " << Num(x + 1.1 * r)
        << "," << Num(y + 0.8 * r) << " " << Num(x - 1.1 * r) << "," << Num(y + 0.8 * r)
        << "\" fill=\"" << color << "\"/>\n";
      return;
    case Marker::kDiamond:
      o << "<polygon points=\"" << Num(x) << "," << Num(y - 1.3 * r) << " " << Num(x + 1.3 * r)
        << "," << Num(y) << " " << Num(x) << "," << Num(y + 1.3 * r) << " " << Num(x - 1.3 * r)
        << "," << Num(y) << "\" fill=\"" << color << "\"/>\n";
      return;
  }
}

// Point labels: each is tried at the places around its marker, then ever farther below and above
// it, and takes the first place that is inside the panel and overlaps no label or marker already
// placed. A label away from its marker gets a leader line.
struct PointLabel {
  double x, y;
  std::string text, color;
};

void PlaceLabels(std::ostringstream& o, const Box& box, std::vector<Box> taken,
                 const std::vector<PointLabel>& labels) {
  constexpr double kGap = 5, kH = kPointFont + 2;
  for (const auto& l : labels) {
    const double w = TextWidth(l.text, kPointFont);
    std::vector<std::pair<double, double>> at = {
        {l.x + kGap, l.y - kH / 2},     {l.x - kGap - w, l.y - kH / 2}, {l.x + kGap, l.y - kH - 2},
        {l.x + kGap, l.y + 2},          {l.x - kGap - w, l.y - kH - 2}, {l.x - kGap - w, l.y + 2},
        {l.x - w / 2, l.y - kH - kGap}, {l.x - w / 2, l.y + kGap}};
    for (int step = 1; step <= 12; ++step) {
      for (double side : {1.0, -1.0}) {
        at.push_back({l.x + 2 * kGap, l.y - kH / 2 + side * step * (kH + 1)});
        at.push_back({l.x - 2 * kGap - w, l.y - kH / 2 + side * step * (kH + 1)});
      }
    }
    Box placed{at[0].first, at[0].second, w, kH};
    bool near = true;
    for (std::size_t i = 0; i < at.size(); ++i) {
      const Box b{at[i].first, at[i].second, w, kH};
      if (!b.Inside(box)) continue;
      if (std::none_of(taken.begin(), taken.end(), [&](const Box& t) { return t.Overlaps(b); })) {
        placed = b;
        near = i < 8;
        break;
      }
    }
    taken.push_back(placed);
    if (!near) {
      const double ax = placed.x > l.x ? placed.x : placed.x + w;
      o << "<line x1=\"" << Num(l.x) << "\" y1=\"" << Num(l.y) << "\" x2=\"" << Num(ax)
        << "\" y2=\"" << Num(placed.y + kH / 2) << "\" stroke=\"#999\" stroke-width=\"0.7\"/>\n";
    }
    o << "<text x=\"" << Num(placed.x) << "\" y=\"" << Num(placed.y + kH - 3) << "\" font-size=\""
      << kPointFont << "\" fill=\"" << l.color << "\">" << Esc(l.text) << "</text>\n";
  }
}

void DrawLine(std::ostringstream& o, const LinePanel& p, const Box& box, const Margins& m,
              int clip_id, int* color_index) {
  Scale sx{0, 1, box.x, box.x + box.w, p.log_x}, sy{0, 1, box.y + box.h, box.y, p.log_y};
  double xlo = std::numeric_limits<double>::infinity(), xhi = -xlo, ylo = xlo, yhi = -xlo;
  for (const auto& s : p.series) {
    for (std::size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
      const double x = sx.T(s.x[i]), y = sy.T(s.y[i]);
      if (!std::isfinite(x) || !std::isfinite(y)) continue;
      xlo = std::min(xlo, x), xhi = std::max(xhi, x);
      ylo = std::min(ylo, y), yhi = std::max(yhi, y);
    }
  }
  for (const auto& h : p.hlines) {
    const double y = sy.T(h.y);
    if (std::isfinite(y)) ylo = std::min(ylo, y), yhi = std::max(yhi, y);
  }
  if (!std::isfinite(xlo)) xlo = 0, xhi = 1, ylo = 0, yhi = 1;
  if (xhi <= xlo) xlo -= 0.5, xhi += 0.5;
  if (yhi <= ylo) ylo -= 0.5, yhi += 0.5;
  const double xpad = p.x_pad * (xhi - xlo), ypad = 0.06 * (yhi - ylo);
  sx.lo = xlo - xpad, sx.hi = xhi + xpad;
  sy.lo = std::isnan(p.y_min) ? ylo - ypad : sy.T(p.y_min);
  sy.hi = std::isnan(p.y_max) ? yhi + ypad : sy.T(p.y_max);
  Frame(o, box);
  Ticks(o, box, sx, sy);
  Labels(o, box, m, p.title, p.xlabel, p.ylabel);
  o << "<clipPath id=\"clip" << clip_id << "\"><rect x=\"" << Num(box.x) << "\" y=\""
    << Num(box.y) << "\" width=\"" << Num(box.w) << "\" height=\"" << Num(box.h)
    << "\"/></clipPath>\n<g clip-path=\"url(#clip" << clip_id << ")\">\n";
  std::vector<Box> markers;
  std::vector<PointLabel> labels;
  const int first_color = *color_index;
  for (const auto& s : p.series) {
    const std::string color = s.color.empty() ? PaletteColor((*color_index)++) : s.color;
    if (s.line) {
      o << "<path fill=\"none\" stroke=\"" << color << "\" stroke-width=\"" << s.width
        << "\" stroke-linejoin=\"round\" d=\"";
      bool pen = false;
      for (std::size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
        const double px = sx(s.x[i]), py = sy(s.y[i]);
        if (!std::isfinite(px) || !std::isfinite(py)) {
          pen = false;
          continue;
        }
        o << (pen ? "L" : "M") << Num(px) << " " << Num(py) << " ";
        pen = true;
      }
      o << "\"/>\n";
    }
    for (std::size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
      const double px = sx(s.x[i]), py = sy(s.y[i]);
      if (!std::isfinite(px) || !std::isfinite(py)) continue;
      if (s.markers) {
        DrawMarker(o, s.marker, px, py, 2.6 + 0.4 * (s.marker != Marker::kCircle), color);
        markers.push_back({px - 3.5, py - 3.5, 7, 7});
      }
      if (i < s.point_labels.size() && !s.point_labels[i].empty())
        labels.push_back({px, py, s.point_labels[i], color});
    }
  }
  for (const auto& h : p.hlines) {
    const double py = sy(h.y);
    if (!std::isfinite(py)) continue;
    o << "<line x1=\"" << Num(box.x) << "\" y1=\"" << Num(py) << "\" x2=\"" << Num(box.x + box.w)
      << "\" y2=\"" << Num(py) << "\" stroke=\"" << h.color << "\" stroke-width=\"1.3\""
      << (h.dashed ? " stroke-dasharray=\"6,3\"" : "") << "/>\n";
  }
  o << "</g>\n";
  VLines(o, box, sx, p.vlines);
  PlaceLabels(o, box, markers, labels);
  const auto entries = Legend(p, first_color);
  const int per_column =
      m.legend_columns > 0 ? (static_cast<int>(entries.size()) + m.legend_columns - 1) /
                                 m.legend_columns
                           : 0;
  for (std::size_t i = 0; i < entries.size(); ++i) {
    const auto& e = entries[i];
    const double lx = box.x + box.w + 12 + static_cast<int>(i) / per_column * m.legend_column_width;
    const double ly = box.y + 6 + static_cast<int>(i) % per_column * kLegendRow;
    o << "<line x1=\"" << Num(lx) << "\" y1=\"" << Num(ly + 6) << "\" x2=\"" << Num(lx + 20)
      << "\" y2=\"" << Num(ly + 6) << "\" stroke=\"" << e.color << "\" stroke-width=\""
      << (e.dashed ? "1.5\" stroke-dasharray=\"6,3" : "2.5") << "\"/>\n";
    if (e.markers) DrawMarker(o, e.marker, lx + 10, ly + 6, 3, e.color);
    o << "<text x=\"" << Num(lx + 25) << "\" y=\"" << Num(ly + 10) << "\" font-size=\""
      << kLegendFont << "\">" << Esc(e.label) << "</text>\n";
  }
}

// Perceptually ordered dark-blue → yellow map (viridis-like anchors).
const double kHeat[6][3] = {{68, 1, 84},   {59, 82, 139},  {33, 145, 140},
                            {94, 201, 98}, {189, 223, 38}, {253, 231, 37}};

std::string HeatColor(double t) {
  t = std::clamp(t, 0.0, 1.0) * 5;
  const int i = std::min(4, static_cast<int>(t));
  const double f = t - i;
  char b[16];
  std::snprintf(b, sizeof b, "#%02x%02x%02x",
                static_cast<int>(kHeat[i][0] + f * (kHeat[i + 1][0] - kHeat[i][0])),
                static_cast<int>(kHeat[i][1] + f * (kHeat[i + 1][1] - kHeat[i][1])),
                static_cast<int>(kHeat[i][2] + f * (kHeat[i + 1][2] - kHeat[i][2])));
  return b;
}

void DrawHeat(std::ostringstream& o, const HeatPanel& p, const Box& box, const Margins& m) {
  double zlo = p.zmin, zhi = p.zmax;
  if (zlo == zhi) {
    zlo = std::numeric_limits<double>::infinity();
    zhi = -zlo;
    for (const auto& r : p.z)
      for (double v : r)
        if (std::isfinite(v)) zlo = std::min(zlo, v), zhi = std::max(zhi, v);
    if (!std::isfinite(zlo)) zlo = 0, zhi = 1;
    if (zhi <= zlo) zhi = zlo + 1;
  }
  const Scale sx{p.x0, p.x1, box.x, box.x + box.w};
  const Scale sy{p.y0, p.y1, box.y + box.h, box.y};
  Frame(o, box);
  // Numeric ticks first: their grid lines lie under the cells, their labels outside the frame.
  if (p.x_categories.empty() && p.y_categories.empty()) Ticks(o, box, sx, sy);
  const std::size_t rows = p.z.size();
  for (std::size_t r = 0; r < rows; ++r) {
    const std::size_t cols = p.z[r].size();
    const double ch = box.h / rows;
    for (std::size_t c = 0; c < cols; ++c) {
      const double cw = box.w / cols;
      const double t = (p.z[r][c] - zlo) / (zhi - zlo);
      const double cx = box.x + c * cw, cy = box.y + box.h - (r + 1) * ch;
      o << "<rect x=\"" << Num(cx) << "\" y=\"" << Num(cy) << "\" width=\"" << Num(cw + 0.4)
        << "\" height=\"" << Num(ch + 0.4) << "\" fill=\"" << HeatColor(t) << "\"/>\n";
      if (p.annotate && p.z[r][c] != 0 && std::isfinite(p.z[r][c])) {
        o << "<text x=\"" << Num(cx + cw / 2) << "\" y=\"" << Num(cy + ch / 2 + 3)
          << "\" text-anchor=\"middle\" font-size=\"" << std::min(9.0, 0.55 * ch) << "\" fill=\""
          << (t > 0.6 ? "#000" : "#fff") << "\">" << TickLabel(p.z[r][c]) << "</text>\n";
      }
    }
  }
  for (std::size_t c = 0; c < p.x_categories.size(); ++c) {
    const double px = box.x + (c + 0.5) * box.w / p.x_categories.size();
    o << "<text transform=\"translate(" << Num(px + 3) << "," << Num(box.y + box.h + 5)
      << ") rotate(-90)\" text-anchor=\"end\" font-size=\"" << kCategoryFont << "\">"
      << Esc(p.x_categories[c]) << "</text>\n";
  }
  for (std::size_t r = 0; r < p.y_categories.size(); ++r) {
    const double py = box.y + box.h - (r + 0.5) * box.h / p.y_categories.size();
    o << "<text x=\"" << Num(box.x - 4) << "\" y=\"" << Num(py + 3)
      << "\" text-anchor=\"end\" font-size=\"" << kCategoryFont << "\">"
      << Esc(p.y_categories[r]) << "</text>\n";
  }
  o << "<rect x=\"" << Num(box.x) << "\" y=\"" << Num(box.y) << "\" width=\"" << Num(box.w)
    << "\" height=\"" << Num(box.h) << "\" fill=\"none\" stroke=\"#222\"/>\n";
  Labels(o, box, m, p.title, p.xlabel, p.ylabel);
  VLines(o, box, sx, p.vlines);
  // Colour bar.
  const double bx = box.x + box.w + 18, bw = 16;
  const int steps = 40;
  for (int i = 0; i < steps; ++i) {
    o << "<rect x=\"" << Num(bx) << "\" y=\"" << Num(box.y + box.h - (i + 1) * box.h / steps)
      << "\" width=\"" << bw << "\" height=\"" << Num(box.h / steps + 0.5) << "\" fill=\""
      << HeatColor((i + 0.5) / steps) << "\"/>\n";
  }
  const Scale sz{zlo, zhi, box.y + box.h, box.y};
  for (const Tick& t : LinearTicks(zlo, zhi, 4)) {
    if (t.value < zlo || t.value > zhi) continue;
    o << "<text x=\"" << Num(bx + bw + 4) << "\" y=\"" << Num(sz(t.value) + 4)
      << "\" font-size=\"10\">" << Esc(t.label) << "</text>\n";
  }
  o << "<text transform=\"translate(" << Num(bx + bw + 44) << "," << Num(box.y + box.h / 2)
    << ") rotate(-90)\" text-anchor=\"middle\" font-size=\"11\">" << Esc(p.zlabel) << "</text>\n";
}

}  // namespace

std::string PaletteColor(int i) {
  static const char* kPalette[] = {"#1f77b4", "#d62728", "#2ca02c", "#ff7f0e",
                                   "#9467bd", "#8c564b", "#e377c2", "#17becf"};
  return kPalette[((i % 8) + 8) % 8];
}

std::string RenderSvg(const Figure& f) {
  const double top = f.title.empty() ? 6 : kFigureTitle;
  const int columns = std::max(1, f.columns);
  const double cell_w = f.width / columns;
  std::ostringstream body;
  auto height_of = [&](const Panel& p) {
    const double own = std::visit([](const auto& q) { return q.height; }, p);
    return own > 0 ? own : f.panel_height;
  };
  std::vector<Margins> margins;
  for (const auto& p : f.panels)
    margins.push_back(std::visit([&](const auto& q) { return MarginsOf(q, height_of(p)); }, p));
  // Stacked panels (one column) share their x axis: one left and one right margin for all, so
  // that the same x is at the same place in every panel.
  if (columns == 1) {
    double left = 0, right = 0;
    for (const auto& m : margins) left = std::max(left, m.left), right = std::max(right, m.right);
    for (auto& m : margins) m.left = left, m.right = right;
  }
  int color_index = 0, col = 0;
  double y = top, row_h = 0;
  for (std::size_t i = 0; i < f.panels.size(); ++i) {
    const int span = std::clamp(std::visit([](const auto& p) { return p.span; }, f.panels[i]), 1,
                                columns);
    const double h = height_of(f.panels[i]);
    if (col + span > columns) y += row_h, col = 0, row_h = 0;
    const Margins& m = margins[i];
    const Box box{col * cell_w + m.left, y + m.top, span * cell_w - m.left - m.right,
                  h - m.top - m.bottom};
    if (const auto* lp = std::get_if<LinePanel>(&f.panels[i])) {
      DrawLine(body, *lp, box, m, static_cast<int>(i), &color_index);
    } else {
      DrawHeat(body, std::get<HeatPanel>(f.panels[i]), box, m);
    }
    col += span;
    row_h = std::max(row_h, h);
  }
  const double height = y + row_h + 6;
  std::ostringstream o;
  o << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << Num(f.width) << "\" height=\""
    << Num(height) << "\" viewBox=\"0 0 " << Num(f.width) << " " << Num(height)
    << "\" font-family=\"Helvetica, Arial, sans-serif\">\n"
    << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  if (!f.title.empty()) {
    o << "<text x=\"" << Num(f.width / 2) << "\" y=\"20\" text-anchor=\"middle\" font-size=\"15\" "
      << "font-weight=\"bold\">" << Esc(f.title) << "</text>\n";
  }
  o << body.str() << "</svg>\n";
  return o.str();
}

absl::Status WriteSvg(const std::filesystem::path& path, const Figure& figure) {
  std::error_code ec;
  if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path(), ec);
  std::ofstream out(path);
  if (!out) return absl::PermissionDeniedError("cannot write " + path.string());
  out << RenderSvg(figure);
  if (!out) return absl::DataLossError("short write to " + path.string());
  return absl::OkStatus();
}

}  // namespace pmon::report
