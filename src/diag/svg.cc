// SVG figures: a tiny element writer, axis layout (nice ticks, estimated text widths), and the
// three figure kinds. Text widths are estimates (sans-serif averages), used only for margins.
#include "diag/svg.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

#include <fmt/format.h>

#include "core/error.h"

namespace muvla::diag {

namespace {

constexpr const char* kClipToken = "@@CLIP@@";
constexpr const char* kTextColour = "#222222";
constexpr const char* kAxisColour = "#444444";
constexpr const char* kGridColour = "#e6e6e6";
constexpr int kTitleHeight = 26;
constexpr int kStripHeight = 16;  // marker / band labels above the plot area
constexpr int kAxisLabelHeight = 20;

// Shortest of "%.2f" with trailing zeros (and a bare '.') removed; -0 prints as 0.
std::string Num(double v) {
  if (!std::isfinite(v)) return "0";
  std::string s = fmt::format("{:.2f}", v);
  while (!s.empty() && s.back() == '0') s.pop_back();
  if (!s.empty() && s.back() == '.') s.pop_back();
  if (s == "-0") s = "0";
  return s;
}

double Round2(double v) { return std::round(v * 100.0) / 100.0; }

size_t CodePoints(const std::string& s) {
  size_t n = 0;
  for (unsigned char c : s) n += (c & 0xC0) != 0x80;
  return n;
}

// Estimated rendered width of `s` at font size `size` (sans-serif averages ~0.56 em).
double TextWidth(const std::string& s, double size) { return double(CodePoints(s)) * size * 0.56; }

// `s` cut to at most `max_chars` code points, with "…" when cut.
std::string Truncate(const std::string& s, size_t max_chars) {
  if (CodePoints(s) <= max_chars || max_chars < 2) return s;
  std::string out;
  size_t n = 0;
  for (size_t i = 0; i < s.size(); ++i) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    if ((c & 0xC0) != 0x80) {
      if (n == max_chars - 1) break;
      ++n;
    }
    out += s[i];
  }
  return out + "\u2026";
}

uint64_t Fnv1a(const std::string& s) {
  uint64_t h = 1469598103934665603ull;
  for (unsigned char c : s) {
    h ^= c;
    h *= 1099511628211ull;
  }
  return h;
}

// Tick label for value v on an axis with tick spacing `step`.
std::string TickLabel(double v, double step) {
  if (std::fabs(v) < step * 1e-6) v = 0;
  const double a = std::max(std::fabs(v), step);
  if (a >= 1e6 || step < 1e-4) return fmt::format("{:.3g}", v);
  const int decimals = std::clamp(int(-std::floor(std::log10(step) + 1e-9)), 0, 6);
  std::string s = fmt::format("{:.{}f}", v, decimals);
  if (s.rfind("-", 0) == 0 && s.find_first_not_of("-0.") == std::string::npos) s = s.substr(1);
  return s;
}

double NiceStep(double lo, double hi, int target) {
  const double raw = (hi - lo) / std::max(1, target - 1);
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  const double norm = raw / mag;
  const double nice = norm < 1.5 ? 1 : norm < 3 ? 2 : norm < 7 ? 5 : 10;
  return nice * mag;
}

std::vector<double> TicksWithStep(double lo, double hi, double step) {
  std::vector<double> ticks;
  const double first = std::ceil(lo / step - 1e-9);
  for (int k = 0; k < 1000; ++k) {
    double v = (first + k) * step;
    if (v > hi + step * 1e-9) break;
    if (std::fabs(v) < step * 1e-9) v = 0;
    ticks.push_back(v);
  }
  return ticks;
}

// A valid (lo < hi, finite) range from data limits that may be equal or unset (NaN).
void WidenDegenerate(double* lo, double* hi) {
  if (!std::isfinite(*lo) || !std::isfinite(*hi)) {
    *lo = 0;
    *hi = 1;
  } else if (*hi <= *lo) {
    const double d = *lo == 0 ? 0.5 : std::fabs(*lo) * 0.1;
    *lo -= d;
    *hi += d;
  }
}

// Element writer for one figure.
class Svg {
 public:
  Svg(int width, int height) : width_(width), height_(height) {
    MUVLA_CHECK(width >= 120 && height >= 80 && width <= 20000 && height <= 20000,
                "figure size {}x{} out of range (120x80 .. 20000x20000)", width, height);
    Rect(0, 0, width, height, "#ffffff");
  }

  void Raw(const std::string& s) { body_ += s; }

  void Rect(double x, double y, double w, double h, const std::string& fill,
            const std::string& extra = "") {
    body_ +=
        fmt::format("<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"{}\"{}/>", Num(x),
                    Num(y), Num(std::max(0.0, w)), Num(std::max(0.0, h)), EscapeXml(fill), extra);
  }

  void Line(double x1, double y1, double x2, double y2, const std::string& stroke, double width,
            const std::string& extra = "") {
    body_ += fmt::format(
        "<line x1=\"{}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"{}\" stroke-width=\"{}\"{}/>",
        Num(x1), Num(y1), Num(x2), Num(y2), EscapeXml(stroke), Num(width), extra);
  }

  // anchor: start | middle | end; rotate in degrees about (x, y).
  void Text(double x, double y, const std::string& text, double size, const std::string& anchor,
            const std::string& fill = kTextColour, double rotate = 0,
            const std::string& extra = "") {
    std::string transform;
    if (rotate != 0)
      transform = fmt::format(" transform=\"rotate({} {} {})\"", Num(rotate), Num(x), Num(y));
    body_ += fmt::format(
        "<text x=\"{}\" y=\"{}\" font-size=\"{}\" text-anchor=\"{}\" fill=\"{}\"{}{}>{}</text>",
        Num(x), Num(y), Num(size), anchor, EscapeXml(fill), transform, extra, EscapeXml(text));
  }

  void Title(const std::string& title) {
    if (!title.empty())
      Text(width_ / 2.0, 19, title, 14, "middle", kTextColour, 0, " font-weight=\"bold\"");
  }

  // The finished root element; a clip-path id derived from the body (deterministic).
  std::string Finish(int marks, const std::string& title) const {
    std::string body = body_;
    const std::string clip = fmt::format("muvla-clip-{:016x}", Fnv1a(body));
    for (size_t p = body.find(kClipToken); p != std::string::npos; p = body.find(kClipToken, p))
      body.replace(p, std::string(kClipToken).size(), clip);
    std::string head = fmt::format(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" class=\"muvla-figure\" width=\"{0}\" "
        "height=\"{1}\" viewBox=\"0 0 {0} {1}\" font-family=\"sans-serif\" font-size=\"12\" "
        "role=\"img\" data-marks=\"{2}\" data-empty=\"{3}\"",
        width_, height_, marks, marks == 0 ? "true" : "false");
    if (!title.empty()) head += fmt::format(" aria-label=\"{}\"", EscapeXml(title));
    head += ">";
    if (!title.empty()) head += "<title>" + EscapeXml(title) + "</title>";
    return head + body + "</svg>";
  }

  int width() const { return width_; }
  int height() const { return height_; }

 private:
  int width_, height_;
  std::string body_;
};

std::string EmptyFigure(int width, int height, const std::string& title) {
  Svg svg(width, height);
  svg.Title(title);
  svg.Rect(0.5, 0.5, width - 1, height - 1, "none", " stroke=\"#cccccc\" stroke-dasharray=\"4 3\"");
  svg.Text(width / 2.0, height / 2.0, "no data", 16, "middle", "#888888", 0,
           " class=\"no-data\" dy=\"0.35em\"");
  return svg.Finish(0, title);
}

// The plot area in pixels (whole numbers) and the data ranges it shows.
struct Frame {
  int left = 0, top = 0, right = 0, bottom = 0;
  double xlo = 0, xhi = 1, ylo = 0, yhi = 1;
  double X(double x) const { return left + (x - xlo) / (xhi - xlo) * (right - left); }
  double Y(double y) const { return bottom - (y - ylo) / (yhi - ylo) * (bottom - top); }
  double w() const { return right - left; }
  double h() const { return bottom - top; }
};

void CheckFrame(const Frame& f, const std::string& what) {
  MUVLA_CHECK(f.right - f.left >= 40 && f.bottom - f.top >= 30,
              "{}: figure too small for its labels (plot area {}x{} px); make it larger", what,
              f.right - f.left, f.bottom - f.top);
}

void PlotAreaRect(Svg* svg, const Frame& f) {
  svg->Raw(
      fmt::format("<rect class=\"plot-area\" x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" "
                  "fill=\"#ffffff\"/>",
                  f.left, f.top, f.right - f.left, f.bottom - f.top));
}

// Data is clipped to the plot area grown by 3 px, so strokes on its edges are not cut in half.
void ClipDef(Svg* svg, const Frame& f) {
  const int pad = 3;
  svg->Raw(
      fmt::format("<defs><clipPath id=\"{}\"><rect x=\"{}\" y=\"{}\" width=\"{}\" "
                  "height=\"{}\"/></clipPath></defs>",
                  kClipToken, f.left - pad, f.top - pad, f.right - f.left + 2 * pad,
                  f.bottom - f.top + 2 * pad));
}

std::string ClipAttr() { return fmt::format(" clip-path=\"url(#{})\"", kClipToken); }

double MaxTickLabelWidth(const std::vector<double>& ticks, double step, double size) {
  double w = 0;
  for (double t : ticks) w = std::max(w, TextWidth(TickLabel(t, step), size));
  return w;
}

void YAxis(Svg* svg, const Frame& f, const std::vector<double>& ticks, double step,
           const std::string& label, bool grid) {
  for (double t : ticks) {
    const double y = Round2(f.Y(t));
    if (grid) svg->Line(f.left, y, f.right, y, kGridColour, 1);
    svg->Line(f.left - 4, y, f.left, y, kAxisColour, 1);
    svg->Text(f.left - 7, y, TickLabel(t, step), 11, "end", kTextColour, 0, " dy=\"0.35em\"");
  }
  svg->Line(f.left, f.top, f.left, f.bottom, kAxisColour, 1);
  if (!label.empty())
    svg->Text(14, (f.top + f.bottom) / 2.0, label, 12, "middle", kTextColour, -90);
}

void XAxisNumeric(Svg* svg, const Frame& f, const std::vector<double>& ticks, double step,
                  const std::string& label, bool grid) {
  for (double t : ticks) {
    const double x = Round2(f.X(t));
    if (grid) svg->Line(x, f.top, x, f.bottom, "#f0f0f0", 1);
    svg->Line(x, f.bottom, x, f.bottom + 4, kAxisColour, 1);
    svg->Text(x, f.bottom + 16, TickLabel(t, step), 11, "middle");
  }
  svg->Line(f.left, f.bottom, f.right, f.bottom, kAxisColour, 1);
  if (!label.empty()) svg->Text((f.left + f.right) / 2.0, svg->height() - 9, label, 12, "middle");
}

struct LegendEntry {
  enum Kind { kLine, kBox, kDash } kind = kLine;
  std::string name, colour;
  double width = 2, opacity = 1;
  bool dashed = false, marker = false;
};

constexpr double kLegendFont = 11;
constexpr int kLegendRow = 17;

// Width the legend needs (0 when there are no entries), at most `cap`.
int LegendWidth(const std::vector<LegendEntry>& entries, double cap) {
  if (entries.empty()) return 0;
  double w = 0;
  for (const LegendEntry& e : entries) w = std::max(w, TextWidth(e.name, kLegendFont));
  return int(std::ceil(std::min(cap, 30 + w + 6)));
}

// The legend in a column starting at (x, y), `width` wide, at most `height` tall.
void DrawLegend(Svg* svg, const std::vector<LegendEntry>& entries, double x, double y, int width,
                double height) {
  if (entries.empty()) return;
  const size_t max_chars = size_t(std::max(2.0, (width - 36) / (kLegendFont * 0.56)));
  size_t fit = size_t(std::max(1.0, std::floor((height - 4) / kLegendRow)));
  const bool overflow = entries.size() > fit;
  if (overflow) fit = std::max<size_t>(1, fit - 1);
  svg->Raw("<g class=\"legend\">");
  for (size_t i = 0; i < entries.size() && i < fit; ++i) {
    const LegendEntry& e = entries[i];
    const double cy = y + 8 + double(i) * kLegendRow;
    switch (e.kind) {
      case LegendEntry::kLine:
        svg->Line(x, cy, x + 22, cy, e.colour, std::clamp(e.width, 1.5, 4.0),
                  fmt::format(" stroke-opacity=\"{}\"{}", Num(std::max(e.opacity, 0.35)),
                              e.dashed ? " stroke-dasharray=\"6 3\"" : ""));
        if (e.marker)
          svg->Raw(fmt::format("<circle cx=\"{}\" cy=\"{}\" r=\"3\" fill=\"{}\"/>", Num(x + 11),
                               Num(cy), EscapeXml(e.colour)));
        break;
      case LegendEntry::kBox:
        svg->Rect(x + 4, cy - 6, 14, 12, e.colour);
        break;
      case LegendEntry::kDash:
        svg->Line(x + 3, cy, x + 19, cy, e.colour, 2.5);
        break;
    }
    svg->Text(x + 28, cy, Truncate(e.name, max_chars), kLegendFont, "start", kTextColour, 0,
              " dy=\"0.35em\"");
  }
  if (overflow)
    svg->Text(x + 28, y + 8 + double(fit) * kLegendRow,
              fmt::format("+{} more", entries.size() - fit), kLegendFont, "start", "#777777", 0,
              " dy=\"0.35em\"");
  svg->Raw("</g>");
}

bool Finite(double v) { return std::isfinite(v); }

}  // namespace

std::string EscapeXml(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (char ch : text) {
    const unsigned char c = static_cast<unsigned char>(ch);
    switch (ch) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&#39;";
        break;
      default:
        if (c < 0x20 && ch != '\t' && ch != '\n' && ch != '\r') break;
        if (c == 0x7F) break;
        out += ch;
    }
  }
  return out;
}

std::string PaletteColour(int i) {
  static const char* kPalette[] = {"#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd",
                                   "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"};
  const int n = int(sizeof(kPalette) / sizeof(kPalette[0]));
  return kPalette[((i % n) + n) % n];
}

std::vector<double> NiceTicks(double lo, double hi, int target, double* step) {
  MUVLA_CHECK(std::isfinite(lo) && std::isfinite(hi) && lo < hi && target >= 2,
              "NiceTicks: need finite lo < hi and target >= 2 (got [{}, {}], {})", lo, hi, target);
  const double s = NiceStep(lo, hi, target);
  if (step) *step = s;
  return TicksWithStep(lo, hi, s);
}

// ---------------------------------------------------------------------------------------------
// Line plot

namespace {

// Calls fn(i, j) for every maximal run [i, j) of the indices k < n with ok(k): the pieces of a
// line between its gaps.
template <class Ok, class Fn>
void ForEachRun(size_t n, Ok ok, Fn fn) {
  for (size_t i = 0; i < n;) {
    if (!ok(i)) {
      ++i;
      continue;
    }
    size_t j = i;
    while (j < n && ok(j)) ++j;
    fn(i, j);
    i = j;
  }
}

}  // namespace

std::string RenderLinePlot(const LinePlot& plot) {
  const size_t ns = plot.series.size();
  double dxlo = INFINITY, dxhi = -INFINITY, dylo = INFINITY, dyhi = -INFINITY;
  int marks = 0;
  for (size_t s = 0; s < ns; ++s) {
    const LineSeries& ls = plot.series[s];
    MUVLA_CHECK(ls.x.size() == ls.y.size(), "line plot '{}': series '{}' has {} x and {} y values",
                plot.title, ls.name, ls.x.size(), ls.y.size());
    MUVLA_CHECK(ls.band.empty() || ls.band.size() == ls.y.size(),
                "line plot '{}': series '{}' has {} band values for {} points", plot.title, ls.name,
                ls.band.size(), ls.y.size());
    for (size_t i = 0; i < ls.x.size(); ++i) {
      if (!Finite(ls.x[i]) || !Finite(ls.y[i])) continue;
      ++marks;
      dxlo = std::min(dxlo, ls.x[i]);
      dxhi = std::max(dxhi, ls.x[i]);
      const double b = ls.band.empty() || !Finite(ls.band[i]) ? 0 : std::fabs(ls.band[i]);
      dylo = std::min(dylo, ls.y[i] - b);
      dyhi = std::max(dyhi, ls.y[i] + b);
    }
  }
  if (marks == 0) return EmptyFigure(plot.width, plot.height, plot.title);

  Frame f;
  // x: the data exactly (or the fixed limits)
  f.xlo = plot.x_min.value_or(dxlo);
  f.xhi = plot.x_max.value_or(dxhi);
  if (plot.x_min && !plot.x_max && f.xhi <= f.xlo) f.xhi = f.xlo + 1;
  if (plot.x_max && !plot.x_min && f.xlo >= f.xhi) f.xlo = f.xhi - 1;
  WidenDegenerate(&f.xlo, &f.xhi);
  // with per-point markers (a sweep over a few x values) the ends get 4% room, so the first
  // and last points do not sit on the axes
  bool any_markers = false;
  for (const LineSeries& ls : plot.series) any_markers |= ls.markers;
  if (any_markers) {
    const double room = 0.04 * (f.xhi - f.xlo);
    if (!plot.x_min) f.xlo -= room;
    if (!plot.x_max) f.xhi += room;
  }
  // y: the data widened to the enclosing ticks (or the fixed limits)
  double ylo = plot.y_min.value_or(dylo), yhi = plot.y_max.value_or(dyhi);
  if (plot.y_min && !plot.y_max && yhi <= ylo) yhi = ylo + 1;
  if (plot.y_max && !plot.y_min && ylo >= yhi) ylo = yhi - 1;
  WidenDegenerate(&ylo, &yhi);
  double ystep = NiceStep(ylo, yhi, 6);
  if (!plot.y_min) ylo = std::floor(ylo / ystep + 1e-9) * ystep;
  if (!plot.y_max) yhi = std::ceil(yhi / ystep - 1e-9) * ystep;
  f.ylo = ylo;
  f.yhi = yhi;
  const std::vector<double> yticks = TicksWithStep(ylo, yhi, ystep);
  double xstep = 1;
  const std::vector<double> xticks = NiceTicks(f.xlo, f.xhi, 7, &xstep);

  std::vector<LegendEntry> legend;
  if (plot.legend) {
    for (size_t s = 0; s < ns; ++s) {
      const LineSeries& ls = plot.series[s];
      if (!ls.legend) continue;
      LegendEntry e;
      e.name = ls.name;
      e.colour = ls.colour.empty() ? PaletteColour(int(s)) : ls.colour;
      e.width = ls.width;
      e.opacity = ls.opacity;
      e.dashed = ls.dashed;
      e.marker = ls.markers;
      legend.push_back(e);
    }
  }
  bool strip = false;
  for (const VMarker& m : plot.markers) strip |= !m.label.empty();
  for (const XBand& b : plot.bands) strip |= !b.label.empty();

  Svg svg(plot.width, plot.height);
  const int legend_w = LegendWidth(legend, plot.width * 0.3);
  f.top = 8 + (plot.title.empty() ? 0 : kTitleHeight) + (strip ? kStripHeight : 0);
  f.left = int(std::ceil(10 + (plot.y_label.empty() ? 0 : kAxisLabelHeight) +
                         MaxTickLabelWidth(yticks, ystep, 11) + 8));
  f.bottom = plot.height - (8 + 20 + (plot.x_label.empty() ? 0 : kAxisLabelHeight));
  f.right = plot.width - 16 - (legend_w > 0 ? legend_w + 12 : 0);
  CheckFrame(f, "line plot '" + plot.title + "'");

  svg.Title(plot.title);
  ClipDef(&svg, f);
  PlotAreaRect(&svg, f);
  // phase bands, then the grid, then data
  for (const XBand& b : plot.bands) {
    if (!Finite(b.x0) || !Finite(b.x1)) continue;
    const double x0 = std::max(std::min(b.x0, b.x1), f.xlo);
    const double x1 = std::min(std::max(b.x0, b.x1), f.xhi);
    if (x1 <= x0) continue;
    svg.Rect(f.X(x0), f.top, f.X(x1) - f.X(x0), f.h(), b.colour, " class=\"xband\"");
    if (!b.label.empty())
      svg.Text((f.X(x0) + f.X(x1)) / 2, f.top - 5, b.label, 10, "middle", "#555555");
  }
  YAxis(&svg, f, yticks, ystep, plot.y_label, true);
  XAxisNumeric(&svg, f, xticks, xstep, plot.x_label, false);

  svg.Raw("<g" + ClipAttr() + ">");
  for (size_t s = 0; s < ns; ++s) {
    const LineSeries& ls = plot.series[s];
    if (ls.band.empty()) continue;
    const std::string colour = ls.colour.empty() ? PaletteColour(int(s)) : ls.colour;
    auto ok = [&](size_t k) { return Finite(ls.x[k]) && Finite(ls.y[k]) && Finite(ls.band[k]); };
    ForEachRun(ls.y.size(), ok, [&](size_t i, size_t j) {
      std::string pts;
      for (size_t k = i; k < j; ++k)
        pts += fmt::format("{}{},{}", pts.empty() ? "" : " ", Num(f.X(ls.x[k])),
                           Num(f.Y(ls.y[k] + std::fabs(ls.band[k]))));
      for (size_t k = j; k-- > i;)
        pts += fmt::format(" {},{}", Num(f.X(ls.x[k])), Num(f.Y(ls.y[k] - std::fabs(ls.band[k]))));
      svg.Raw(
          fmt::format("<polygon class=\"band\" data-series=\"{}\" points=\"{}\" fill=\"{}\" "
                      "fill-opacity=\"{}\" stroke=\"none\"/>",
                      s, pts, EscapeXml(colour), Num(0.2 * std::clamp(ls.opacity, 0.0, 1.0))));
    });
  }
  for (size_t s = 0; s < ns; ++s) {
    const LineSeries& ls = plot.series[s];
    const std::string colour = EscapeXml(ls.colour.empty() ? PaletteColour(int(s)) : ls.colour);
    const std::string style = fmt::format(
        "stroke=\"{}\" stroke-width=\"{}\" stroke-opacity=\"{}\"{}", colour, Num(ls.width),
        Num(std::clamp(ls.opacity, 0.0, 1.0)), ls.dashed ? " stroke-dasharray=\"6 3\"" : "");
    auto ok = [&](size_t k) { return Finite(ls.x[k]) && Finite(ls.y[k]); };
    ForEachRun(ls.y.size(), ok, [&](size_t i, size_t j) {
      if (j - i == 1) {
        svg.Raw(
            fmt::format("<circle class=\"series-point\" data-series=\"{}\" cx=\"{}\" cy=\"{}\" "
                        "r=\"{}\" fill=\"{}\" fill-opacity=\"{}\"/>",
                        s, Num(f.X(ls.x[i])), Num(f.Y(ls.y[i])), Num(std::max(2.5, ls.width * 1.5)),
                        colour, Num(std::clamp(ls.opacity, 0.0, 1.0))));
      } else {
        std::string d;
        for (size_t k = i; k < j; ++k)
          d += fmt::format("{}{} {}", k == i ? "M" : " L", Num(f.X(ls.x[k])), Num(f.Y(ls.y[k])));
        svg.Raw(
            fmt::format("<path class=\"series\" data-series=\"{}\" d=\"{}\" fill=\"none\" {} "
                        "stroke-linejoin=\"round\" stroke-linecap=\"round\"/>",
                        s, d, style));
      }
    });
  }
  svg.Raw("</g>");
  // per-point markers: not clipped (a circle on the plot area's edge stays whole), but only
  // for points inside the axis limits
  for (size_t s = 0; s < ns; ++s) {
    const LineSeries& ls = plot.series[s];
    if (!ls.markers) continue;
    const std::string colour = EscapeXml(ls.colour.empty() ? PaletteColour(int(s)) : ls.colour);
    for (size_t k = 0; k < ls.y.size(); ++k) {
      const double x = ls.x[k], y = ls.y[k];
      if (!Finite(x) || !Finite(y) || x < f.xlo || x > f.xhi || y < f.ylo || y > f.yhi) continue;
      svg.Raw(
          fmt::format("<circle class=\"point\" data-series=\"{}\" cx=\"{}\" cy=\"{}\" "
                      "r=\"3.2\" fill=\"{}\" stroke=\"#ffffff\" stroke-width=\"1\"/>",
                      s, Num(f.X(x)), Num(f.Y(y)), colour));
    }
  }
  for (const VMarker& m : plot.markers) {
    if (!Finite(m.x) || m.x < f.xlo || m.x > f.xhi) continue;
    const double x = Round2(f.X(m.x));
    svg.Line(x, f.top, x, f.bottom, m.colour, 1.2, " stroke-dasharray=\"4 3\" class=\"vmarker\"");
    if (!m.label.empty()) svg.Text(x, f.top - 5, m.label, 10, "middle", m.colour);
  }
  DrawLegend(&svg, legend, f.right + 12, f.top, legend_w, f.h());
  return svg.Finish(marks, plot.title);
}

// ---------------------------------------------------------------------------------------------
// Heatmap

std::string ColourMapHex(ColourMap map, double t) {
  // viridis at 0, 0.1, ..., 1 (matplotlib); RdBu (ColorBrewer, 7 classes) reversed
  static const uint32_t kViridis[] = {0x440154, 0x482475, 0x414487, 0x355f8d, 0x2a788e, 0x21918c,
                                      0x22a884, 0x44bf70, 0x7ad151, 0xbddf26, 0xfde725};
  static const uint32_t kDiverging[] = {0x2166ac, 0x67a9cf, 0xd1e5f0, 0xf7f7f7,
                                        0xfddbc7, 0xef8a62, 0xb2182b};
  if (!std::isfinite(t)) return kNoValueColour;
  const uint32_t* stops = map == ColourMap::kViridis ? kViridis : kDiverging;
  const int n = map == ColourMap::kViridis ? 11 : 7;
  t = std::clamp(t, 0.0, 1.0);
  const double pos = t * (n - 1);
  const int i = std::min(int(pos), n - 2);
  const double u = pos - i;
  int rgb[3];
  for (int k = 0; k < 3; ++k) {
    const int shift = 16 - 8 * k;
    const double a = double((stops[i] >> shift) & 0xFF), b = double((stops[i + 1] >> shift) & 0xFF);
    rgb[k] = std::clamp(int(std::lround(a + (b - a) * u)), 0, 255);
  }
  return fmt::format("#{:02x}{:02x}{:02x}", rgb[0], rgb[1], rgb[2]);
}

namespace {

// Indices 0, stride, 2·stride, ... with at most `max_shown` of n.
std::vector<int> LabelSubset(int n, int max_shown) {
  std::vector<int> idx;
  if (n <= 0 || max_shown <= 0) return idx;
  const int stride = (n + max_shown - 1) / max_shown;
  for (int i = 0; i < n; i += stride) idx.push_back(i);
  return idx;
}

}  // namespace

std::string RenderHeatmap(const Heatmap& map) {
  MUVLA_CHECK(
      map.rows >= 0 && map.cols >= 0 && map.values.size() == size_t(map.rows) * size_t(map.cols),
      "heatmap '{}': {} values for {}x{} cells", map.title, map.values.size(), map.rows, map.cols);
  MUVLA_CHECK(map.row_labels.empty() || map.row_labels.size() == size_t(map.rows),
              "heatmap '{}': {} row labels for {} rows", map.title, map.row_labels.size(),
              map.rows);
  MUVLA_CHECK(map.col_labels.empty() || map.col_labels.size() == size_t(map.cols),
              "heatmap '{}': {} column labels for {} columns", map.title, map.col_labels.size(),
              map.cols);
  double dlo = INFINITY, dhi = -INFINITY;
  int marks = 0;
  for (double v : map.values) {
    if (!Finite(v)) continue;
    ++marks;
    dlo = std::min(dlo, v);
    dhi = std::max(dhi, v);
  }
  if (marks == 0) return EmptyFigure(map.width, map.height, map.title);
  double vmin = map.vmin.value_or(dlo), vmax = map.vmax.value_or(dhi);
  if (map.colour_map == ColourMap::kDiverging && !map.vmin && !map.vmax) {
    const double m = std::max(std::fabs(dlo), std::fabs(dhi));
    vmin = -m;
    vmax = m;
  }
  if (!(vmax > vmin)) {  // constant data, or a fixed limit on the wrong side of the data
    if (map.vmin && !map.vmax)
      vmax = vmin + 1;
    else if (map.vmax && !map.vmin)
      vmin = vmax - 1;
    else
      WidenDegenerate(&vmin, &vmax);
  }

  auto label = [](const std::vector<std::string>& labels, int i) {
    return labels.empty() ? std::to_string(i) : labels[size_t(i)];
  };
  const std::vector<int> rows_shown = LabelSubset(map.rows, map.max_row_labels);
  const std::vector<int> cols_shown = LabelSubset(map.cols, map.max_col_labels);
  double row_w = 0, col_w = 0;
  for (int r : rows_shown)
    row_w = std::max(row_w, TextWidth(Truncate(label(map.row_labels, r), 24), 10));
  for (int c : cols_shown)
    col_w = std::max(col_w, TextWidth(Truncate(label(map.col_labels, c), 24), 10));
  double cstep = 1;
  const std::vector<double> cticks = NiceTicks(vmin, vmax, 5, &cstep);
  const double cb_label_w = MaxTickLabelWidth(cticks, cstep, 10);
  bool strip = false;
  for (const VMarker& m : map.markers) strip |= !m.label.empty();

  Svg svg(map.width, map.height);
  Frame f;
  f.xlo = 0;
  f.xhi = map.cols;
  f.ylo = 0;
  f.yhi = map.rows;
  f.top = 8 + (map.title.empty() ? 0 : kTitleHeight) + (strip ? kStripHeight : 0);
  f.left = int(std::ceil(10 + (map.y_label.empty() ? 0 : kAxisLabelHeight) + row_w + 7));
  const int cb_w = 14;
  f.right = int(std::floor(map.width - (8 + (map.value_label.empty() ? 0 : kAxisLabelHeight) +
                                        cb_label_w + 7 + cb_w + 14)));
  // column labels: horizontal when they fit between shown columns, else rotated 45°
  const double spacing = (f.right - f.left) * double(cols_shown.size() > 1 ? cols_shown[1] : 1) /
                         std::max(1, map.cols);
  const bool rotate = col_w > spacing * 0.9;
  // a rotated label of the first column reaches about 0.71 × its width left of the column
  if (rotate) f.left = std::max(f.left, int(std::ceil(col_w * 0.71 + 2)));
  const int col_label_h = rotate ? int(std::ceil(col_w * 0.71 + 12)) : 18;
  f.bottom = map.height - (8 + col_label_h + (map.x_label.empty() ? 0 : kAxisLabelHeight));
  CheckFrame(f, "heatmap '" + map.title + "'");
  const double cw = f.w() / map.cols, ch = f.h() / map.rows;

  svg.Title(map.title);
  PlotAreaRect(&svg, f);
  svg.Raw("<g class=\"cells\" shape-rendering=\"crispEdges\">");
  for (int r = 0; r < map.rows; ++r) {
    const double y0 = Round2(f.top + r * ch), y1 = Round2(f.top + (r + 1) * ch);
    for (int c = 0; c < map.cols; ++c) {
      const double x0 = Round2(f.left + c * cw), x1 = Round2(f.left + (c + 1) * cw);
      const double v = map.values[size_t(r) * map.cols + c];
      const std::string fill = Finite(v) ? ColourMapHex(map.colour_map, (v - vmin) / (vmax - vmin))
                                         : std::string(kNoValueColour);
      svg.Raw(fmt::format("<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"{}\"/>",
                          Num(x0), Num(y0), Num(x1 - x0), Num(y1 - y0), fill));
    }
  }
  svg.Raw("</g>");
  svg.Rect(f.left, f.top, f.w(), f.h(), "none", " stroke=\"#888888\" stroke-width=\"1\"");
  for (int r : rows_shown) {
    const double y = f.top + (r + 0.5) * ch;
    svg.Line(f.left - 3, y, f.left, y, kAxisColour, 1);
    svg.Text(f.left - 6, y, Truncate(label(map.row_labels, r), 24), 10, "end", kTextColour, 0,
             " dy=\"0.35em\"");
  }
  for (int c : cols_shown) {
    const double x = f.left + (c + 0.5) * cw;
    svg.Line(x, f.bottom, x, f.bottom + 3, kAxisColour, 1);
    const std::string text = Truncate(label(map.col_labels, c), 24);
    if (rotate)
      svg.Text(x + 3, f.bottom + 10, text, 10, "end", kTextColour, -45);
    else
      svg.Text(x, f.bottom + 15, text, 10, "middle");
  }
  if (!map.y_label.empty())
    svg.Text(14, (f.top + f.bottom) / 2.0, map.y_label, 12, "middle", kTextColour, -90);
  if (!map.x_label.empty())
    svg.Text((f.left + f.right) / 2.0, map.height - 9, map.x_label, 12, "middle");
  for (const VMarker& m : map.markers) {
    if (!Finite(m.x) || m.x < 0 || m.x > map.cols) continue;
    const double x = Round2(f.X(m.x));
    svg.Line(x, f.top, x, f.bottom, "#ffffff", 2.2, " class=\"vmarker-halo\"");
    svg.Line(x, f.top, x, f.bottom, m.colour, 1.2, " stroke-dasharray=\"4 3\" class=\"vmarker\"");
    if (!m.label.empty()) svg.Text(x, f.top - 5, m.label, 10, "middle", m.colour);
  }
  // colour bar: 64 slices, vmin at the bottom
  const double bx = f.right + 14;
  svg.Raw("<g class=\"colour-bar\" shape-rendering=\"crispEdges\">");
  const int slices = 64;
  for (int i = 0; i < slices; ++i) {
    const double y0 = Round2(f.bottom - (i + 1) * f.h() / slices);
    const double y1 = Round2(f.bottom - i * f.h() / slices);
    svg.Rect(bx, y0, cb_w, y1 - y0, ColourMapHex(map.colour_map, (i + 0.5) / slices));
  }
  svg.Raw("</g>");
  svg.Rect(bx, f.top, cb_w, f.h(), "none", " stroke=\"#888888\" stroke-width=\"1\"");
  for (double t : cticks) {
    const double y = Round2(f.bottom - (t - vmin) / (vmax - vmin) * f.h());
    svg.Line(bx + cb_w, y, bx + cb_w + 4, y, kAxisColour, 1);
    svg.Text(bx + cb_w + 7, y, TickLabel(t, cstep), 10, "start", kTextColour, 0, " dy=\"0.35em\"");
  }
  if (!map.value_label.empty())
    svg.Text(map.width - 12, (f.top + f.bottom) / 2.0, map.value_label, 12, "middle", kTextColour,
             -90);
  return svg.Finish(marks, map.title);
}

// ---------------------------------------------------------------------------------------------
// Grouped bar chart

std::string RenderBarChart(const BarChart& chart) {
  const size_t ng = chart.groups.size(), ns = chart.series.size();
  int marks = 0;
  bool any_reference = false;
  for (const BarSeries& s : chart.series) {
    MUVLA_CHECK(s.values.size() == ng, "bar chart '{}': series '{}' has {} values for {} groups",
                chart.title, s.name, s.values.size(), ng);
    MUVLA_CHECK((s.lo.empty() && s.hi.empty()) || (s.lo.size() == ng && s.hi.size() == ng),
                "bar chart '{}': series '{}' needs lo and hi with one value per group ({})",
                chart.title, s.name, ng);
    MUVLA_CHECK(s.reference.empty() || s.reference.size() == ng,
                "bar chart '{}': series '{}' has {} reference values for {} groups", chart.title,
                s.name, s.reference.size(), ng);
    for (double v : s.values) marks += Finite(v);
    for (double v : s.reference) any_reference |= Finite(v);
  }
  if (marks == 0) return EmptyFigure(chart.width, chart.height, chart.title);
  MUVLA_CHECK(std::isfinite(chart.y_min) && std::isfinite(chart.y_max) && chart.y_min < chart.y_max,
              "bar chart '{}': y range [{}, {}] is empty", chart.title, chart.y_min, chart.y_max);

  Frame f;
  f.ylo = chart.y_min;
  f.yhi = chart.y_max;
  double ystep = 1;
  const std::vector<double> yticks = NiceTicks(f.ylo, f.yhi, 6, &ystep);
  std::vector<LegendEntry> legend;
  if (chart.legend) {
    for (size_t s = 0; s < ns; ++s) {
      LegendEntry e;
      e.kind = LegendEntry::kBox;
      e.name = chart.series[s].name;
      e.colour = chart.series[s].colour.empty() ? PaletteColour(int(s)) : chart.series[s].colour;
      legend.push_back(e);
    }
    if (any_reference) {
      LegendEntry e;
      e.kind = LegendEntry::kDash;
      e.name = chart.reference_label;
      e.colour = "#000000";
      legend.push_back(e);
    }
  }
  const int legend_w = LegendWidth(legend, chart.width * 0.3);
  f.left = int(std::ceil(10 + (chart.y_label.empty() ? 0 : kAxisLabelHeight) +
                         MaxTickLabelWidth(yticks, ystep, 11) + 8));
  f.right = chart.width - 16 - (legend_w > 0 ? legend_w + 12 : 0);
  double slot = double(f.right - f.left) / double(std::max<size_t>(1, ng));
  double label_w = 0;
  for (const std::string& g : chart.groups)
    label_w = std::max(label_w, TextWidth(Truncate(g, 28), 11));
  const bool rotate = label_w > slot * 0.95;
  if (rotate && ng > 0) {  // the first group's label, rotated 30°, must not leave the figure
    const double first_w = TextWidth(Truncate(chart.groups[0], 28), 11) * 0.87;
    f.left = std::max(f.left, int(std::ceil(first_w - slot / 2)));
    slot = double(f.right - f.left) / double(ng);
  }
  const int label_h = rotate ? int(std::ceil(label_w * 0.5 + 18)) : 20;
  f.top = 8 + (chart.title.empty() ? 0 : kTitleHeight) + (chart.value_labels ? 8 : 0);
  f.bottom = chart.height - (8 + label_h + (chart.x_label.empty() ? 0 : kAxisLabelHeight));
  CheckFrame(f, "bar chart '" + chart.title + "'");

  Svg svg(chart.width, chart.height);
  svg.Title(chart.title);
  ClipDef(&svg, f);
  PlotAreaRect(&svg, f);
  YAxis(&svg, f, yticks, ystep, chart.y_label, true);
  const double base = f.Y(std::clamp(0.0, f.ylo, f.yhi));
  const double bw = slot * 0.8 / double(std::max<size_t>(1, ns));
  auto clampy = [&](double v) { return f.Y(std::clamp(v, f.ylo, f.yhi)); };
  std::string labels;
  svg.Raw("<g" + ClipAttr() + ">");
  for (size_t g = 0; g < ng; ++g) {
    for (size_t s = 0; s < ns; ++s) {
      const BarSeries& bs = chart.series[s];
      const std::string colour = bs.colour.empty() ? PaletteColour(int(s)) : bs.colour;
      const double x = f.left + g * slot + slot * 0.1 + s * bw;
      const double cx = x + bw / 2;
      const double v = bs.values[g];
      double top_y = INFINITY, bottom_y = -INFINITY;  // the extent of the bar and error bar
      if (Finite(v)) {
        const double y = clampy(v);
        svg.Rect(x + bw * 0.06, std::min(y, base), bw * 0.88, std::fabs(base - y), colour,
                 " class=\"bar\"");
        top_y = std::min(y, base);
        bottom_y = std::max(y, base);
      }
      if (!bs.lo.empty() && Finite(bs.lo[g]) && Finite(bs.hi[g])) {
        const double y0 = clampy(bs.lo[g]), y1 = clampy(bs.hi[g]);
        const double cap = std::min(bw * 0.2, 6.0);
        svg.Line(cx, y0, cx, y1, "#333333", 1.2, " class=\"error-bar\"");
        svg.Line(cx - cap, y0, cx + cap, y0, "#333333", 1.2);
        svg.Line(cx - cap, y1, cx + cap, y1, "#333333", 1.2);
        top_y = std::min({top_y, y0, y1});
        bottom_y = std::max({bottom_y, y0, y1});
      }
      if (!bs.reference.empty() && Finite(bs.reference[g])) {
        const double y = clampy(bs.reference[g]);
        svg.Line(x + bw * 0.02, y, x + bw * 0.98, y, "#000000", 2.5, " class=\"reference\"");
      }
      if (chart.value_labels && Finite(v)) {  // above a bar, below one that hangs down
        const double ly = v >= std::clamp(0.0, f.ylo, f.yhi)
                              ? std::max(double(f.top) - 2, top_y - 4)
                              : std::min(double(f.bottom) - 2, bottom_y + 11);
        labels += fmt::format(
            "<text x=\"{}\" y=\"{}\" font-size=\"10\" text-anchor=\"middle\" "
            "fill=\"{}\" class=\"value\">{}</text>",
            Num(cx), Num(ly), kTextColour,
            fmt::format("{:.{}f}", v, std::clamp(chart.value_decimals, 0, 6)));
      }
    }
  }
  svg.Raw("</g>");
  svg.Raw(labels);
  svg.Line(f.left, base, f.right, base, kAxisColour, 1);
  if (base != f.bottom) svg.Line(f.left, f.bottom, f.right, f.bottom, kAxisColour, 1);
  for (size_t g = 0; g < ng; ++g) {
    const double cx = f.left + (g + 0.5) * slot;
    const std::string text = Truncate(chart.groups[g], 28);
    if (rotate)
      svg.Text(cx + 4, f.bottom + 12, text, 11, "end", kTextColour, -30);
    else
      svg.Text(cx, f.bottom + 16, text, 11, "middle");
  }
  if (!chart.x_label.empty())
    svg.Text((f.left + f.right) / 2.0, chart.height - 9, chart.x_label, 12, "middle");
  DrawLegend(&svg, legend, f.right + 12, f.top, legend_w, f.h());
  return svg.Finish(marks, chart.title);
}

}  // namespace muvla::diag
