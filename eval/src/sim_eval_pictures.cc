// The pictures of `pmon eval --report DIR` (docs/eval.md, "Pictures"): the training-set curve
// (overall, and one small panel per event), a confusion matrix per monitor and for the controller
// (event names on both axes, counts in the cells), and accuracy against compute per policy with
// the controller's λ sweep (log compute axis, every point named).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "pmon/eval/sim_eval.h"
#include "sim_eval_standalone.h"
#include "pmon/framework/status.h"
#include "pmon/report/plot.h"

namespace pmon::eval {
namespace {

using report::Figure;
using report::HeatPanel;
using report::LinePanel;
using report::Series;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr int kCurveColumns = 5;          // small multiples: 5 × 5 panels for the 25 events
constexpr double kCurveFloorMargin = 0.2;  // of a 10 % step: the lowest point stays off the frame
constexpr double kMinComputeUs = 1e-3;    // below: ran no monitor (no place on a log axis)
constexpr double kSameComputeRel = 1e-3;  // sweep points this close (relative) are one point

std::string Fmt(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

Figure Curve(const SimEvalResult& r, const std::string& name, const std::vector<CurvePoint>& pts) {
  Figure f;
  f.title =
      "Recognition accuracy against training-set size (" + name + "; cf. the paper's Fig. 10)";
  f.width = 1100;
  f.columns = kCurveColumns;
  LinePanel overall;
  overall.title = "overall, test set " + std::filesystem::path(r.test.file).filename().string();
  overall.xlabel = "training examples per event";
  overall.ylabel = "accuracy (%)";
  overall.span = kCurveColumns;
  overall.x_pad = 0.01;
  overall.height = 300;
  Series s;
  s.label = name;
  s.markers = true;
  for (const auto& p : pts) {
    s.x.push_back(p.per_event);
    s.y.push_back(100 * p.accuracy);
  }
  overall.series.push_back(s);
  overall.hlines.push_back({.y = 97, .label = "paper, 20/event: 97 %"});
  overall.hlines.push_back({.y = 81.5, .label = "paper, 4/event: 81.5 %", .color = "#06c"});
  f.panels.push_back(overall);
  // One panel per event on one shared axis (from the lowest per-event value, in steps of 10 %, to
  // 100 %), the overall curve in grey behind each.
  double lowest = 100;
  for (const auto& p : pts) {
    if (std::isnan(p.accuracy)) continue;
    for (double a : p.per_event_accuracy)
      if (!std::isnan(a)) lowest = std::min(lowest, 100 * a);
  }
  const double y_min = std::max(0.0, 10 * std::floor(lowest / 10 - kCurveFloorMargin));
  Series all = s;
  all.label.clear();
  all.color = "#bbb";
  all.markers = false;
  all.width = 1.0;
  for (std::size_t e = 0; e < r.events.size(); ++e) {
    LinePanel per;
    const bool bottom = e + kCurveColumns >= r.events.size();
    per.xlabel = bottom ? "examples per event" : "";
    per.ylabel = e % kCurveColumns == 0 ? "accuracy (%)" : "";
    per.y_min = y_min;
    per.y_max = 102;
    per.height = bottom ? 170 : 150;
    per.legend = false;
    per.x_pad = 0.04;
    Series se;
    se.color = report::PaletteColor(0);
    se.markers = true;
    se.width = 1.2;
    double last = kNaN;
    for (const auto& p : pts) {
      se.x.push_back(p.per_event);
      last = std::isnan(p.accuracy) ? kNaN : 100 * p.per_event_accuracy[e];
      se.y.push_back(last);
    }
    per.title = r.events[e] + (std::isnan(last) ? "" : Fmt(": %.0f %%", last));
    per.series = {all, se};
    f.panels.push_back(per);
  }
  return f;
}

Figure Confusion(const SimEvalResult& r, const MethodStats& s) {
  Figure f;
  f.title = "Confusion of " + s.name + " (rows: true, columns: predicted; none = no answer)";
  f.width = 720;
  HeatPanel h;
  h.title = s.name + ", " + Fmt("%.1f", 100 * s.accuracy()) + " % correct";
  h.xlabel = "predicted event";
  h.ylabel = "true event";
  h.zlabel = "windows";
  // e1 in the top row: the heat map's row 0 is at the bottom, so the rows go in reversed.
  for (auto row = s.confusion.rbegin(); row != s.confusion.rend(); ++row)
    h.z.push_back(std::vector<double>(row->begin(), row->end()));
  h.x0 = 0.5;
  h.x1 = r.events.size() + 1.5;
  h.y0 = 0.5;
  h.y1 = r.events.size() + 0.5;
  h.x_categories = r.events;
  h.x_categories.push_back("none");
  h.y_categories.assign(r.events.rbegin(), r.events.rend());
  h.annotate = true;
  f.panels = {h};
  f.panel_height = 640;
  return f;
}

Figure Tradeoff(const TestResult& t, const std::string& what) {
  Figure f;
  f.title = "Accuracy against mean compute per verdict (" + what + ")";
  f.width = 1000;
  LinePanel p;
  p.title = "test set " + std::filesystem::path(t.file).filename().string();
  p.xlabel = "mean compute per verdict (µs, log scale)";
  p.ylabel = "accuracy (%)";
  p.log_x = true;
  p.x_pad = 0.08;
  static constexpr report::Marker kShapes[] = {report::Marker::kCircle, report::Marker::kSquare,
                                               report::Marker::kTriangle,
                                               report::Marker::kDiamond};
  int c = 0;
  std::string undrawn;  // points that ran no monitor: no place on a log axis
  auto note = [&](const std::string& label, double acc) {
    undrawn += (undrawn.empty() ? "" : ", ") + label + Fmt(" (%.1f %%)", 100 * acc);
  };
  auto point = [&](const std::string& label, double us, double acc) {
    if (!(us >= kMinComputeUs)) return note(label, acc);
    Series s;
    s.label = label;
    s.color = report::PaletteColor(c);
    s.marker = kShapes[c % 4];
    ++c;
    s.markers = true;
    s.line = false;
    s.x = {us};
    s.y = {100 * acc};
    s.point_labels = {label};
    p.series.push_back(s);
  };
  for (const auto& s : t.monitors) point(s.name + " alone", s.mean_compute_us(), s.accuracy());
  for (const auto& s : t.fusion) {
    if (s.name != "controller") point(s.name, s.mean_compute_us(), s.accuracy());
  }
  // The sweep: consecutive λ that give the same point are one label ("λ 3000…1e+06").
  Series sw;
  sw.label = "controller, λ sweep (λ: µs per error)";
  sw.color = "#000";
  sw.markers = true;
  for (std::size_t i = 0; i < t.sweep.size();) {
    std::size_t j = i + 1;
    while (j < t.sweep.size() && t.sweep[j].accuracy == t.sweep[i].accuracy &&
           std::abs(t.sweep[j].mean_compute_us - t.sweep[i].mean_compute_us) <=
               kSameComputeRel * t.sweep[i].mean_compute_us) {
      ++j;
    }
    std::string label = "λ " + Fmt("%.0f", t.sweep[i].lambda_us);
    if (j > i + 1) label += "…" + Fmt("%.0f", t.sweep[j - 1].lambda_us);
    if (t.sweep[i].mean_compute_us >= kMinComputeUs) {
      sw.x.push_back(t.sweep[i].mean_compute_us);
      sw.y.push_back(100 * t.sweep[i].accuracy);
      sw.point_labels.push_back(label);
    } else {
      note("controller at " + label, t.sweep[i].accuracy);
    }
    i = j;
  }
  p.series.push_back(sw);
  if (!undrawn.empty()) p.title += "; not drawn (no monitor run, 0 µs): " + undrawn;
  f.panels = {p};
  f.panel_height = 440;
  return f;
}

}  // namespace

absl::Status WriteSimEvalPictures(const SimEvalResult& r, const std::filesystem::path& dir) {
  for (const auto& [name, pts] : r.curve) {
    PMON_RETURN_IF_ERROR(report::WriteSvg(dir / ("curve_" + name + ".svg"), Curve(r, name, pts)));
  }
  for (const auto& s : r.test.monitors) {
    PMON_RETURN_IF_ERROR(report::WriteSvg(dir / ("confusion_" + s.name + ".svg"), Confusion(r, s)));
  }
  for (const auto& s : r.test.fusion) {
    if (s.name == "controller")
      PMON_RETURN_IF_ERROR(report::WriteSvg(dir / "confusion_controller.svg", Confusion(r, s)));
  }
  PMON_RETURN_IF_ERROR(report::WriteSvg(dir / "tradeoff.svg", Tradeoff(r.test, "nominal test set")));
  if (r.has_robust) {
    PMON_RETURN_IF_ERROR(report::WriteSvg(dir / "tradeoff_robust.svg",
                                          Tradeoff(r.robust, "widened-variation test set")));
  }
  PMON_RETURN_IF_ERROR(internal::WriteStandalonePicture(r.standalone, dir));
  return absl::OkStatus();
}

}  // namespace pmon::eval
