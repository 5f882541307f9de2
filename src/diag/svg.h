// Figures for the diagnostics report: line plots, heatmaps and grouped bar charts rendered as
// standalone SVG strings (our own code, no dependencies).
//
// Contract of every Render* function:
//  - Returns one root element `<svg xmlns=... width=W height=H viewBox="0 0 W H" ...>` that is
//    valid standalone (as a .svg file) and inline in HTML. Text uses the generic `sans-serif`
//    font; nothing refers to anything outside the string (no fonts, images, scripts or links).
//  - The root carries data-marks="N", the number of data marks drawn (line plots: finite points
//    over all series; heatmaps: finite cells; bar charts: finite bars), and data-empty="true"
//    when N == 0, in which case the figure shows a visible "no data" text (and its title).
//  - Every caller string (titles, labels, names, colours) is XML-escaped.
//  - Deterministic: the same input gives the same bytes. Coordinates are printed with at most
//    2 decimals; the plot area's edges are whole pixels, so a point at an axis limit lands on
//    the plot area's edge exactly.
//  - Mismatched input sizes (x vs y, values vs groups, ...) throw core::Error naming the series.
//  - Structure readers may rely on (tests, the report checker): the plot area is
//    <rect class="plot-area" x y width height>; a line plot draws each finite run of a series as
//    <path class="series" data-series="i" d="M x y L x y ..."> (a run of one point as
//    <circle class="series-point" data-series="i">), per-point markers as
//    <circle class="point" data-series="i">; heatmap cells are the <rect>s of <g class="cells">, in
//    row-major order (row 0 at the top); bars are <rect class="bar">.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace muvla::diag {

// &, <, >, " and ' as entities; control characters other than tab/newline/CR (not allowed in
// XML 1.0) are dropped. Valid for element text and attribute values (XML and HTML).
std::string EscapeXml(std::string_view text);

// Colour number i (cycling) of a 10-colour categorical palette, "#rrggbb".
std::string PaletteColour(int i);

// Ticks for an axis over [lo, hi]: multiples of a 1-2-5 × 10^k step chosen so that about
// `target` ticks fall inside [lo, hi] (lo < hi, both finite). Returns the ticks in [lo, hi]
// (inclusive, up to rounding) in increasing order and sets *step when given.
std::vector<double> NiceTicks(double lo, double hi, int target = 6, double* step = nullptr);

// A vertical line at data coordinate x (heatmaps: a column position, c = the left edge of
// column c) with a label above the plot area.
struct VMarker {
  double x = 0;
  std::string label;
  std::string colour = "#444444";
};

// A shaded x-range [x0, x1] (a phase), labelled above the plot area.
struct XBand {
  double x0 = 0, x1 = 0;
  std::string colour = "#f2e6b3";
  std::string label;
};

struct LineSeries {
  std::string name;
  std::vector<double> x, y;  // same length; a NaN x or y leaves a gap in the line
  std::string colour;        // "#rrggbb" or any SVG colour; empty = PaletteColour(index)
  double width = 1.6;        // stroke width in px
  double opacity = 1.0;      // stroke opacity
  bool dashed = false;
  bool legend = true;        // listed in the legend
  bool markers = false;      // a circle at every finite point (sweeps with few x values)
  std::vector<double> band;  // empty, or per point: y ± band[i] shaded (NaN = no band there)
};

struct LinePlot {
  std::string title, x_label, y_label;
  std::vector<LineSeries> series;
  std::vector<VMarker> markers;
  std::vector<XBand> bands;
  int width = 640, height = 360;
  bool legend = true;  // false: no legend at all; true: the series with legend == true
  // Fixed axis limits; unset: x spans the finite data exactly, y the data (and bands) widened
  // to the enclosing ticks. Data outside the limits is clipped to the plot area.
  std::optional<double> x_min, x_max, y_min, y_max;
};

std::string RenderLinePlot(const LinePlot& plot);

enum class ColourMap {
  kViridis,    // sequential, dark purple (vmin) → yellow (vmax)
  kDiverging,  // blue (vmin) → near-white (middle) → red (vmax); auto range symmetric about 0
};

// The colour map at t ∈ [0, 1] (clamped; NaN = the "no value" grey), "#rrggbb".
std::string ColourMapHex(ColourMap map, double t);
// The colour drawn for NaN heatmap cells.
inline constexpr const char* kNoValueColour = "#d9d9d9";

struct Heatmap {
  std::string title, x_label, y_label;
  std::string value_label;  // colour bar caption
  int rows = 0, cols = 0;
  std::vector<double> values;  // rows*cols, row-major, row 0 drawn at the top; NaN = grey
  std::vector<std::string> row_labels, col_labels;  // empty = indices 0..n-1; else n each
  int max_row_labels = 16, max_col_labels = 16;     // at most this many shown (evenly spaced)
  ColourMap colour_map = ColourMap::kViridis;
  // Colour range; unset: the finite data's min / max (kDiverging: ±max|v|). Values outside
  // are drawn with the end colours.
  std::optional<double> vmin, vmax;
  std::vector<VMarker> markers;  // x in column units (phase boundaries)
  int width = 640, height = 360;
};

std::string RenderHeatmap(const Heatmap& map);

struct BarSeries {
  std::string name;
  std::string colour;             // empty = PaletteColour(index)
  std::vector<double> values;     // one per group; NaN = no bar
  std::vector<double> lo, hi;     // empty, or one per group: error bar ends (NaN = none)
  std::vector<double> reference;  // empty, or one per group: reference mark (NaN = none)
};

struct BarChart {
  std::string title, x_label, y_label;
  std::vector<std::string> groups;
  std::vector<BarSeries> series;
  std::string reference_label = "paper";  // legend entry of the reference marks
  double y_min = 0, y_max = 1;            // values outside are clipped
  bool value_labels = false;              // the value above each bar
  int value_decimals = 2;
  bool legend = true;
  int width = 640, height = 360;
};

std::string RenderBarChart(const BarChart& chart);

}  // namespace muvla::diag
