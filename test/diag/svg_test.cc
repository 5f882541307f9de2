// SVG figures: coordinates parsed back against the obvious linear map onto the plot area, NaN
// gaps, escaping, empty figures, mark counts, colour-map ends, determinism, well-formed XML.
#include "diag/svg.h"

#include <cmath>
#include <limits>
#include <regex>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "core/error.h"

namespace muvla::diag {
namespace {

const double kNaN = std::numeric_limits<double>::quiet_NaN();

// Every start tag "<name ...>" / "<name .../>" in `svg` whose text begins with `prefix`
// (e.g. "<path class=\"series\"").
std::vector<std::string> Tags(const std::string& svg, const std::string& prefix) {
  std::vector<std::string> out;
  for (size_t p = svg.find(prefix); p != std::string::npos; p = svg.find(prefix, p + 1))
    out.push_back(svg.substr(p, svg.find('>', p) - p + 1));
  return out;
}

std::string Attr(const std::string& tag, const std::string& name) {
  std::smatch m;
  const std::regex re("[\\s<]" + name + "=\"([^\"]*)\"");
  if (!std::regex_search(tag, m, re)) return "<none>";
  return m[1];
}

double NumAttr(const std::string& tag, const std::string& name) {
  const std::string v = Attr(tag, name);
  EXPECT_NE(v, "<none>") << name << " missing in " << tag;
  return v == "<none>" ? kNaN : std::stod(v);
}

std::vector<std::pair<double, double>> PathPoints(const std::string& d) {
  std::vector<std::pair<double, double>> pts;
  const std::regex re("[ML]\\s*(-?[0-9.]+) (-?[0-9.]+)");
  for (auto it = std::sregex_iterator(d.begin(), d.end(), re); it != std::sregex_iterator(); ++it)
    pts.emplace_back(std::stod((*it)[1]), std::stod((*it)[2]));
  return pts;
}

struct Area {
  double x, y, w, h;
};

Area PlotArea(const std::string& svg) {
  const std::vector<std::string> r = Tags(svg, "<rect class=\"plot-area\"");
  EXPECT_EQ(r.size(), 1u);
  if (r.empty()) return {0, 0, 1, 1};
  return {NumAttr(r[0], "x"), NumAttr(r[0], "y"), NumAttr(r[0], "width"), NumAttr(r[0], "height")};
}

// A small XML well-formedness check: balanced tags, quoted attributes, known entities only, no
// raw '<' or '&' in text or attribute values, a single <svg> root. Empty string = fine.
std::string XmlProblem(const std::string& s) {
  std::vector<std::string> stack;
  int roots = 0;
  auto entity_ok = [&](size_t i) {
    for (const char* e : {"&amp;", "&lt;", "&gt;", "&quot;", "&#39;"})
      if (s.compare(i, std::string(e).size(), e) == 0) return true;
    return false;
  };
  size_t i = 0;
  while (i < s.size()) {
    if (s[i] == '&') {
      if (!entity_ok(i)) return "bad entity at " + std::to_string(i) + ": " + s.substr(i, 12);
      ++i;
      continue;
    }
    if (s[i] != '<') {
      if (stack.empty()) return "text outside the root at " + std::to_string(i);
      ++i;
      continue;
    }
    if (s.compare(i, 2, "</") == 0) {
      const size_t e = s.find('>', i);
      const std::string name = s.substr(i + 2, e - i - 2);
      if (stack.empty() || stack.back() != name) return "unbalanced </" + name + ">";
      stack.pop_back();
      i = e + 1;
      continue;
    }
    size_t j = i + 1;
    while (j < s.size() && (std::isalnum(static_cast<unsigned char>(s[j])) || s[j] == '-')) ++j;
    const std::string name = s.substr(i + 1, j - i - 1);
    if (name.empty()) return "bad tag at " + std::to_string(i);
    if (stack.empty()) {
      if (name != "svg") return "root is <" + name + ">";
      ++roots;
    }
    // attributes
    while (true) {
      while (j < s.size() && s[j] == ' ') ++j;
      if (s.compare(j, 2, "/>") == 0) {
        j += 2;
        break;
      }
      if (s[j] == '>') {
        stack.push_back(name);
        ++j;
        break;
      }
      const size_t eq = s.find("=\"", j);
      if (eq == std::string::npos) return "attribute without =\" in <" + name + ">";
      for (size_t k = j; k < eq; ++k)
        if (!(std::isalnum(static_cast<unsigned char>(s[k])) || s[k] == '-' || s[k] == ':'))
          return "bad attribute name in <" + name + ">: " + s.substr(j, eq - j);
      const size_t close = s.find('"', eq + 2);
      for (size_t k = eq + 2; k < close; ++k) {
        if (s[k] == '<') return "raw '<' in an attribute of <" + name + ">";
        if (s[k] == '&' && !entity_ok(k)) return "bad entity in an attribute of <" + name + ">";
      }
      j = close + 1;
    }
    i = j;
  }
  if (!stack.empty()) return "unclosed <" + stack.back() + ">";
  if (roots != 1) return "expected one root, got " + std::to_string(roots);
  return "";
}

LineSeries Series(std::vector<double> x, std::vector<double> y, std::string name = "s") {
  LineSeries s;
  s.name = std::move(name);
  s.x = std::move(x);
  s.y = std::move(y);
  return s;
}

TEST(Svg, LinePlotMapsDataLimitsOntoPlotAreaCorners) {
  LinePlot p;
  p.title = "mapping";
  p.x_label = "x";
  p.y_label = "y";
  p.y_min = -1;
  p.y_max = 3;
  p.series = {Series({10, 12.5, 15, 17.5, 20}, {-1, 0, 1, 2, 3})};
  const std::string svg = RenderLinePlot(p);
  ASSERT_EQ(XmlProblem(svg), "");
  const Area a = PlotArea(svg);
  EXPECT_EQ(a.x, std::round(a.x));  // whole pixels
  EXPECT_EQ(a.y, std::round(a.y));
  const std::vector<std::string> paths = Tags(svg, "<path class=\"series\"");
  ASSERT_EQ(paths.size(), 1u);
  const auto pts = PathPoints(Attr(paths[0], "d"));
  ASSERT_EQ(pts.size(), 5u);
  // corners exactly (the plot area has whole-pixel edges), interior points to print precision
  double worst_corner = 0, worst = 0;
  worst_corner = std::max({std::fabs(pts[0].first - a.x), std::fabs(pts[0].second - (a.y + a.h)),
                           std::fabs(pts[4].first - (a.x + a.w)), std::fabs(pts[4].second - a.y)});
  for (size_t i = 0; i < pts.size(); ++i) {
    const double ex = a.x + (p.series[0].x[i] - 10) / 10 * a.w;
    const double ey = a.y + a.h - (p.series[0].y[i] + 1) / 4 * a.h;
    worst = std::max({worst, std::fabs(pts[i].first - ex), std::fabs(pts[i].second - ey)});
  }
  EXPECT_LE(worst_corner, 1e-6) << "worst corner error " << worst_corner << " px";
  EXPECT_LE(worst, 0.005 + 1e-9) << "worst point error " << worst << " px";
}

TEST(Svg, LinePlotAutoRangeSpansXAndEndsYOnTicks) {
  LinePlot p;
  p.series = {Series({0, 1, 2, 3, 4}, {0.03, 0.5, 0.97, 0.2, 0.6})};
  const std::string svg = RenderLinePlot(p);
  ASSERT_EQ(XmlProblem(svg), "");
  const Area a = PlotArea(svg);
  const auto pts = PathPoints(Attr(Tags(svg, "<path class=\"series\"")[0], "d"));
  ASSERT_EQ(pts.size(), 5u);
  EXPECT_NEAR(pts[0].first, a.x, 1e-6);
  EXPECT_NEAR(pts[4].first, a.x + a.w, 1e-6);
  // y widened to [0, 1]: 0.03 sits 3% above the bottom, 0.97 3% below the top
  EXPECT_NEAR(pts[0].second, a.y + a.h * 0.97, 0.006);
  EXPECT_NEAR(pts[2].second, a.y + a.h * 0.03, 0.006);
  EXPECT_NE(svg.find(">0.0</text>"), std::string::npos);
  EXPECT_NE(svg.find(">1.0</text>"), std::string::npos);
}

TEST(Svg, NanSplitsTheLine) {
  LinePlot p;
  p.series = {Series({0, 1, 2, 3, 4, 5, 6}, {1, 2, kNaN, 3, 4, kNaN, 5}),
              Series({0, kNaN, 2}, {1, 1, 1}, "x-gap")};
  const std::string svg = RenderLinePlot(p);
  ASSERT_EQ(XmlProblem(svg), "");
  const std::vector<std::string> paths = Tags(svg, "<path class=\"series\" data-series=\"0\"");
  ASSERT_EQ(paths.size(), 2u);
  EXPECT_EQ(PathPoints(Attr(paths[0], "d")).size(), 2u);
  EXPECT_EQ(PathPoints(Attr(paths[1], "d")).size(), 2u);
  // a run of one point is a dot, not an invisible one-point path
  EXPECT_EQ(Tags(svg, "<circle class=\"series-point\" data-series=\"0\"").size(), 1u);
  EXPECT_EQ(Tags(svg, "<circle class=\"series-point\" data-series=\"1\"").size(), 2u);
  EXPECT_EQ(Tags(svg, "<path class=\"series\" data-series=\"1\"").size(), 0u);
  EXPECT_NE(svg.find("data-marks=\"7\""), std::string::npos);  // 5 + 2 finite points
}

TEST(Svg, EscapesCallerText) {
  const std::string evil = "a<b & \"c\">'d'";
  const std::string escaped = "a&lt;b &amp; &quot;c&quot;&gt;&#39;d&#39;";
  EXPECT_EQ(EscapeXml(evil), escaped);
  EXPECT_EQ(EscapeXml(std::string("x\x01y\x1f\tz", 6)), "xy\tz");

  LinePlot lp;
  lp.title = evil;
  lp.x_label = evil;
  lp.y_label = evil;
  lp.series = {Series({0, 1}, {0, 1}, evil)};
  lp.series[0].colour = "red\" onload=\"x";
  lp.markers = {{0.5, evil, "#000000"}};
  lp.bands = {{0, 0.5, "#eeeeee", evil}};
  Heatmap hm;
  hm.title = hm.x_label = hm.y_label = hm.value_label = evil;
  hm.rows = 1;
  hm.cols = 2;
  hm.values = {0, 1};
  hm.row_labels = {evil};
  hm.col_labels = {evil, "ok"};
  hm.markers = {{1, evil, "#000000"}};
  BarChart bc;
  bc.title = bc.x_label = bc.y_label = bc.reference_label = evil;
  bc.groups = {evil};
  bc.series = {{evil, "", {0.5}, {0.4}, {0.6}, {0.55}}};
  for (const std::string& svg : {RenderLinePlot(lp), RenderHeatmap(hm), RenderBarChart(bc)}) {
    EXPECT_EQ(XmlProblem(svg), "") << svg.substr(0, 400);
    EXPECT_EQ(svg.find(evil), std::string::npos);
    EXPECT_EQ(svg.find("onload=\"x"), std::string::npos);
    EXPECT_NE(svg.find(escaped), std::string::npos);
  }
}

TEST(Svg, EmptyFiguresSayNoData) {
  LinePlot lp;
  lp.title = "nothing here";
  lp.series = {Series({0, 1, 2}, {kNaN, kNaN, kNaN})};
  LinePlot none;
  Heatmap hm0;
  Heatmap hm_nan;
  hm_nan.rows = 2;
  hm_nan.cols = 2;
  hm_nan.values = {kNaN, kNaN, kNaN, kNaN};
  BarChart bc;
  bc.groups = {"a", "b"};
  bc.series = {{"s", "", {kNaN, kNaN}, {}, {}, {}}};
  BarChart bc0;
  for (const std::string& svg : {RenderLinePlot(lp), RenderLinePlot(none), RenderHeatmap(hm0),
                                 RenderHeatmap(hm_nan), RenderBarChart(bc), RenderBarChart(bc0)}) {
    EXPECT_EQ(XmlProblem(svg), "");
    EXPECT_NE(svg.find("data-empty=\"true\""), std::string::npos);
    EXPECT_NE(svg.find("data-marks=\"0\""), std::string::npos);
    EXPECT_NE(svg.find(">no data</text>"), std::string::npos);
    EXPECT_NE(svg.find("viewBox=\"0 0 "), std::string::npos);
  }
  EXPECT_NE(RenderLinePlot(lp).find(">nothing here</text>"), std::string::npos);
}

TEST(Svg, DataMarksCountFiniteMarks) {
  LinePlot lp;
  lp.series = {Series({0, 1, 2}, {1, 2, 3}), Series({0, 1, 2}, {1, kNaN, 3}, "b")};
  lp.series[1].markers = true;
  const std::string line = RenderLinePlot(lp);
  EXPECT_NE(line.find("data-marks=\"5\" data-empty=\"false\""), std::string::npos);
  EXPECT_EQ(Tags(line, "<circle class=\"point\"").size(), 2u);

  Heatmap hm;
  hm.rows = 3;
  hm.cols = 4;
  hm.values.assign(12, 0.5);
  hm.values[1] = hm.values[7] = kNaN;
  hm.values[0] = 0;
  const std::string heat = RenderHeatmap(hm);
  EXPECT_EQ(XmlProblem(heat), "");
  EXPECT_NE(heat.find("data-marks=\"10\""), std::string::npos);

  BarChart bc;
  bc.groups = {"g1", "g2", "g3"};
  bc.series = {{"a", "", {0.2, 0.4, 0.6}, {}, {}, {}}, {"b", "", {0.1, kNaN, 0.9}, {}, {}, {}}};
  const std::string bars = RenderBarChart(bc);
  EXPECT_EQ(XmlProblem(bars), "");
  EXPECT_NE(bars.find("data-marks=\"5\""), std::string::npos);
  EXPECT_EQ(Tags(bars, "class=\"bar\"").size(), 5u);
}

TEST(Svg, HeatmapCellColoursFollowTheColourMap) {
  EXPECT_EQ(ColourMapHex(ColourMap::kViridis, 0), "#440154");
  EXPECT_EQ(ColourMapHex(ColourMap::kViridis, 1), "#fde725");
  EXPECT_EQ(ColourMapHex(ColourMap::kViridis, -3), "#440154");  // clamped
  EXPECT_EQ(ColourMapHex(ColourMap::kDiverging, 0.5), "#f7f7f7");
  EXPECT_EQ(ColourMapHex(ColourMap::kViridis, kNaN), kNoValueColour);

  Heatmap hm;
  hm.rows = 2;
  hm.cols = 3;
  hm.values = {2, 4, 3, kNaN, 10, -5};  // fixed range [2, 4]: 10 and -5 clamp to the ends
  hm.vmin = 2;
  hm.vmax = 4;
  const std::string svg = RenderHeatmap(hm);
  ASSERT_EQ(XmlProblem(svg), "");
  const size_t g = svg.find("<g class=\"cells\"");
  ASSERT_NE(g, std::string::npos);
  const std::string cells_xml = svg.substr(g, svg.find("</g>", g) - g);
  const std::vector<std::string> cells = Tags(cells_xml, "<rect");
  ASSERT_EQ(cells.size(), 6u);
  const std::vector<std::string> want = {
      "#440154",      "#fde725", ColourMapHex(ColourMap::kViridis, 0.5),
      kNoValueColour, "#fde725", "#440154"};
  for (size_t i = 0; i < 6; ++i) EXPECT_EQ(Attr(cells[i], "fill"), want[i]) << "cell " << i;

  // the cells tile the plot area: the first starts at its top-left, the last ends bottom-right
  const Area a = PlotArea(svg);
  EXPECT_NEAR(NumAttr(cells[0], "x"), a.x, 1e-6);
  EXPECT_NEAR(NumAttr(cells[0], "y"), a.y, 1e-6);
  EXPECT_NEAR(NumAttr(cells[5], "x") + NumAttr(cells[5], "width"), a.x + a.w, 1e-6);
  EXPECT_NEAR(NumAttr(cells[5], "y") + NumAttr(cells[5], "height"), a.y + a.h, 1e-6);

  // diverging, auto: symmetric about 0, so -2 is the low end and 1 is 3/4 of the way
  Heatmap d;
  d.rows = 1;
  d.cols = 2;
  d.values = {-2, 1};
  d.colour_map = ColourMap::kDiverging;
  const std::string dsvg = RenderHeatmap(d);
  const size_t dg = dsvg.find("<g class=\"cells\"");
  const std::vector<std::string> dc = Tags(dsvg.substr(dg, dsvg.find("</g>", dg) - dg), "<rect");
  ASSERT_EQ(dc.size(), 2u);
  EXPECT_EQ(Attr(dc[0], "fill"), "#2166ac");
  EXPECT_EQ(Attr(dc[1], "fill"), ColourMapHex(ColourMap::kDiverging, 0.75));
}

TEST(Svg, HeatmapLabelsAndMarkers) {
  Heatmap hm;
  hm.rows = 64;
  hm.cols = 25;
  for (int i = 0; i < 64 * 25; ++i) hm.values.push_back(i % 7);
  hm.markers = {{3, "cue ends", "#000000"}, {18, "act", "#000000"}, {99, "off the map", "#000"}};
  const std::string svg = RenderHeatmap(hm);
  ASSERT_EQ(XmlProblem(svg), "");
  // 64 rows, at most 16 labels: every 4th (0, 4, ..., 60)
  EXPECT_NE(svg.find(">60</text>"), std::string::npos);
  EXPECT_EQ(svg.find(">61</text>"), std::string::npos);
  const std::vector<std::string> m = Tags(svg, "<line");
  int markers = 0;
  for (const std::string& t : m) markers += t.find("class=\"vmarker\"") != std::string::npos;
  EXPECT_EQ(markers, 2);
  const Area a = PlotArea(svg);
  for (const std::string& t : m) {
    if (t.find("class=\"vmarker\"") == std::string::npos) continue;
    const double x = NumAttr(t, "x1");
    const double col = (x - a.x) / a.w * 25;
    EXPECT_TRUE(std::fabs(col - 3) < 0.01 || std::fabs(col - 18) < 0.01) << "marker at " << col;
  }
  EXPECT_NE(svg.find("class=\"colour-bar\""), std::string::npos);
}

TEST(Svg, BarHeightsMatchValues) {
  BarChart bc;
  bc.groups = {"a", "b"};
  bc.series = {{"s", "#123456", {1, 0.25}, {0.8, 0.2}, {1.2, 0.3}, {0.9, kNaN}}};
  bc.value_labels = true;
  const std::string svg = RenderBarChart(bc);
  ASSERT_EQ(XmlProblem(svg), "");
  const Area a = PlotArea(svg);
  const std::vector<std::string> bars = Tags(svg, "<rect x");
  std::vector<std::string> b;
  for (const std::string& t : bars)
    if (t.find("class=\"bar\"") != std::string::npos) b.push_back(t);
  ASSERT_EQ(b.size(), 2u);
  EXPECT_NEAR(NumAttr(b[0], "y"), a.y, 1e-6);  // value 1 = y_max: the top edge
  EXPECT_NEAR(NumAttr(b[0], "y") + NumAttr(b[0], "height"), a.y + a.h, 1e-6);
  EXPECT_NEAR(NumAttr(b[1], "height"), a.h * 0.25, 0.011);
  EXPECT_EQ(Attr(b[0], "fill"), "#123456");
  int refs = 0, errs = 0;
  for (const std::string& t : Tags(svg, "<line")) {
    refs += t.find("class=\"reference\"") != std::string::npos;
    errs += t.find("class=\"error-bar\"") != std::string::npos;
  }
  EXPECT_EQ(refs, 1);
  EXPECT_EQ(errs, 2);
  EXPECT_NE(svg.find(">paper</text>"), std::string::npos);  // legend entry for the dashes
  EXPECT_NE(svg.find(">0.25</text>"), std::string::npos);   // value label
  EXPECT_NE(svg.find(">1.00</text>"), std::string::npos);
}

TEST(Svg, LegendListsOnlyFlaggedSeries) {
  LinePlot p;
  for (int k = 0; k < 64; ++k) {
    LineSeries s = Series({0, 1, 2}, {double(k), k + 1.0, k + 0.5}, "token " + std::to_string(k));
    s.legend = false;
    s.opacity = 0.2;
    p.series.push_back(s);
  }
  p.series.push_back(Series({0, 1, 2}, {30, 31, 30.5}, "mean"));
  const std::string svg = RenderLinePlot(p);
  ASSERT_EQ(XmlProblem(svg), "");
  const size_t g = svg.find("<g class=\"legend\">");
  ASSERT_NE(g, std::string::npos);
  const std::string legend = svg.substr(g, svg.find("</g>", g) - g);
  EXPECT_NE(legend.find(">mean</text>"), std::string::npos);
  EXPECT_EQ(legend.find("token"), std::string::npos);
  p.legend = false;
  EXPECT_EQ(RenderLinePlot(p).find("class=\"legend\""), std::string::npos);
}

TEST(Svg, DeterministicAndDistinctClipIds) {
  auto make = [](double shift) {
    LinePlot p;
    p.series = {Series({0, 1, 2}, {0.1 + shift, 0.7, 0.3})};
    p.series[0].band = {0.05, 0.1, kNaN};
    p.bands = {{0, 1, "#eeeeee", "cue"}};
    return RenderLinePlot(p);
  };
  EXPECT_EQ(make(0), make(0));
  const std::string a = make(0), b = make(0.2);
  const std::string ida = Attr(Tags(a, "<clipPath")[0], "id"),
                    idb = Attr(Tags(b, "<clipPath")[0], "id");
  EXPECT_NE(ida, idb);  // two figures inline in one page must not share a clip path
  EXPECT_NE(a.find("clip-path=\"url(#" + ida + ")\""), std::string::npos);
  EXPECT_EQ(a.find("@@"), std::string::npos);
}

TEST(Svg, NiceTicksAre125Steps) {
  double step = 0;
  const std::vector<double> unit = NiceTicks(0, 1, 6, &step);
  EXPECT_DOUBLE_EQ(step, 0.2);
  ASSERT_EQ(unit.size(), 6u);
  for (size_t i = 0; i < unit.size(); ++i) EXPECT_NEAR(unit[i], 0.2 * double(i), 1e-12);
  // many ranges: the step is 1, 2 or 5 × 10^k, ticks are multiples of it, 3..12 of them
  double worst = 0;
  for (double lo : {-1234.5, -3.0, 0.0, 0.001, 7.0}) {
    for (double span : {1e-3, 0.37, 1.0, 9.9, 250.0, 1e5}) {
      const std::vector<double> t = NiceTicks(lo, lo + span, 6, &step);
      const double mant = step / std::pow(10, std::floor(std::log10(step) + 1e-12));
      EXPECT_TRUE(std::fabs(mant - 1) < 1e-9 || std::fabs(mant - 2) < 1e-9 ||
                  std::fabs(mant - 5) < 1e-9)
          << "step " << step;
      EXPECT_GE(t.size(), 3u) << lo << " + " << span;
      EXPECT_LE(t.size(), 12u) << lo << " + " << span;
      for (double v : t) {
        worst = std::max(worst, std::fabs(v / step - std::round(v / step)));
        EXPECT_GE(v, lo - step * 1e-6);
        EXPECT_LE(v, lo + span + step * 1e-6);
      }
    }
  }
  EXPECT_LE(worst, 1e-6) << "worst tick off its step grid by " << worst << " steps";
  EXPECT_THROW(NiceTicks(1, 1), core::Error);
}

TEST(Svg, OddInputsStayWellFormed) {
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<std::string> figs;
  auto line = [&](std::vector<double> x, std::vector<double> y) {
    LinePlot p;
    p.title = "odd";
    p.series = {Series(std::move(x), std::move(y))};
    p.series[0].markers = true;
    p.markers = {{0, "m", "#000000"}};
    figs.push_back(RenderLinePlot(p));
  };
  line({3}, {7});                         // one point
  line({0, 1, 2}, {5, 5, 5});             // constant
  line({2, 1, 0}, {-1e9, 0, 1e9});        // descending x, huge y
  line({0, 1, 2, 3}, {inf, 1, -inf, 2});  // infinities are gaps
  line({0, 1}, {1e-12, 2e-12});           // tiny range
  Heatmap one;
  one.rows = one.cols = 1;
  one.values = {3};
  figs.push_back(RenderHeatmap(one));
  Heatmap wide;
  wide.rows = 2;
  wide.cols = 300;
  wide.values.assign(600, 1);
  wide.values[0] = 0;
  wide.col_labels.assign(300, "a long column label");
  figs.push_back(RenderHeatmap(wide));
  BarChart neg;
  neg.y_min = -1;
  neg.y_max = 1;
  neg.groups = {"a", "b", "a group label long enough that it has to be rotated"};
  neg.series = {{"s", "", {-0.5, 2, 0.3}, {-0.7, 0.9, kNaN}, {-0.3, 1.1, kNaN}, {}}};
  neg.value_labels = true;
  figs.push_back(RenderBarChart(neg));
  for (size_t i = 0; i < figs.size(); ++i) {
    EXPECT_EQ(XmlProblem(figs[i]), "") << "figure " << i;
    EXPECT_NE(figs[i].find("data-empty=\"false\""), std::string::npos) << "figure " << i;
    EXPECT_EQ(figs[i].find("nan"), std::string::npos) << "figure " << i;
    EXPECT_EQ(figs[i].find("inf"), std::string::npos) << "figure " << i;
  }
}

TEST(Svg, MismatchedSizesThrowNamingTheSeries) {
  LinePlot p;
  p.series = {Series({0, 1}, {0}, "short-series")};
  try {
    RenderLinePlot(p);
    FAIL() << "no error";
  } catch (const core::Error& e) {
    EXPECT_NE(std::string(e.what()).find("short-series"), std::string::npos) << e.what();
  }
  BarChart bc;
  bc.groups = {"a", "b"};
  bc.series = {{"lonely-bars", "", {0.5}, {}, {}, {}}};
  try {
    RenderBarChart(bc);
    FAIL() << "no error";
  } catch (const core::Error& e) {
    EXPECT_NE(std::string(e.what()).find("lonely-bars"), std::string::npos) << e.what();
  }
  Heatmap hm;
  hm.rows = 2;
  hm.cols = 2;
  hm.values = {1, 2, 3};
  EXPECT_THROW(RenderHeatmap(hm), core::Error);
}

}  // namespace
}  // namespace muvla::diag
