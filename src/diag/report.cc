// The diagnostics report as one self-contained HTML page (inline CSS, no scripts).
#include "diag/report.h"

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <cstring>
#include <set>

#include <fmt/format.h>

#include "core/error.h"
#include "core/files.h"
#include "diag/svg.h"

namespace muvla::diag {

namespace {

constexpr const char* kCss = R"css(
:root { color-scheme: light; }
* { box-sizing: border-box; }
body { margin: 0; background: #eef0f3; color: #1f2328; line-height: 1.5;
  font-family: system-ui, -apple-system, "Segoe UI", Roboto, "Helvetica Neue", Arial, sans-serif; }
.page { max-width: 1160px; margin: 0 auto; padding: 28px 36px 48px; background: #ffffff;
  min-height: 100vh; box-shadow: 0 0 0 1px #dde1e6; }
h1 { font-size: 1.75em; margin: 0 0 14px; letter-spacing: -0.01em; }
h2 { font-size: 1.3em; margin: 0 0 10px; }
a { color: #0b5cad; text-decoration: none; }
a:hover { text-decoration: underline; }
table.meta { border-collapse: collapse; font-size: 0.9em; margin-bottom: 6px; }
table.meta th { text-align: left; font-weight: 600; color: #57606a; padding: 2px 18px 2px 0;
  vertical-align: top; white-space: nowrap; }
table.meta td { padding: 2px 0; word-break: break-word; }
nav.toc { background: #f6f8fa; border: 1px solid #d8dee4; border-radius: 8px;
  padding: 10px 20px 12px; margin: 18px 0 8px; }
nav.toc h2 { font-size: 1em; margin: 0 0 4px; color: #57606a; text-transform: uppercase;
  letter-spacing: 0.05em; }
nav.toc ol { margin: 0; padding-left: 1.6em; columns: 2 280px; column-gap: 32px; }
nav.toc li { break-inside: avoid; }
section { border-top: 1px solid #d8dee4; margin-top: 30px; padding-top: 18px; }
p { margin: 0 0 10px; max-width: 80ch; }
code, pre { font-family: ui-monospace, "DejaVu Sans Mono", "Liberation Mono", Menlo, Consolas,
  monospace; font-size: 0.88em; }
p code, td code { background: #f0f2f5; border-radius: 4px; padding: 1px 5px; }
pre { background: #24292f; color: #e6edf3; border-radius: 8px; padding: 10px 14px;
  overflow-x: auto; margin: 0 0 14px; white-space: pre-wrap; word-break: break-all; }
.figures { display: flex; flex-wrap: wrap; gap: 18px; margin: 6px 0 14px; align-items: flex-start; }
figure.figure { margin: 0; flex: 0 1 auto; max-width: 100%; background: #ffffff;
  border: 1px solid #d8dee4; border-radius: 8px; padding: 10px; }
figure.figure > svg, figure.figure > img, figure.figure > video { display: block; max-width: 100%;
  height: auto; }
figure.figure > video { background: #000000; }
figcaption { font-size: 0.88em; color: #57606a; margin-top: 6px; max-width: 640px; }
.table-wrap { overflow-x: auto; margin: 8px 0 16px; }
table.data { border-collapse: collapse; font-size: 0.9em; min-width: 40%; }
table.data caption { caption-side: top; text-align: left; font-weight: 600; padding: 0 0 6px; }
table.data th, table.data td { padding: 5px 12px; border-bottom: 1px solid #e4e8ec;
  text-align: left; vertical-align: top; }
table.data thead th { background: #f6f8fa; border-bottom: 2px solid #d0d7de; white-space: nowrap; }
table.data tbody tr:nth-child(even) td { background: #fafbfc; }
table.data .num { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
p.data-files { font-size: 0.9em; color: #57606a; }
footer { margin-top: 40px; font-size: 0.8em; color: #8c959f; }
)css";

std::string Esc(const std::string& s) { return EscapeXml(s); }

// Text with `code` spans (an unmatched last backtick stays literal).
std::string Paragraph(const std::string& text) {
  std::vector<size_t> ticks;
  for (size_t i = 0; i < text.size(); ++i)
    if (text[i] == '`') ticks.push_back(i);
  if (ticks.size() % 2) ticks.pop_back();
  std::string out;
  size_t pos = 0;
  for (size_t k = 0; k < ticks.size(); k += 2) {
    out += Esc(text.substr(pos, ticks[k] - pos));
    out += "<code>" + Esc(text.substr(ticks[k] + 1, ticks[k + 1] - ticks[k] - 1)) + "</code>";
    pos = ticks[k + 1] + 1;
  }
  return out + Esc(text.substr(pos));
}

// "0.83", "-1e-3", "12%", "0.81 ± 0.04", "0.70 [0.61, 0.78]": a number first, then only
// digits, signs, brackets, separators, '%' and '±'.
bool LooksNumeric(const std::string& s) {
  if (s.empty()) return false;
  const char* begin = s.c_str();
  char* end = nullptr;
  std::strtod(begin, &end);
  if (end == begin) return false;
  if (s.find_first_of("0123456789") == std::string::npos) return false;  // "inf", "nan"
  for (const char* p = end; *p; ++p) {
    const unsigned char c = static_cast<unsigned char>(*p);
    if (c == 0xC2 && static_cast<unsigned char>(p[1]) == 0xB1) {  // ±
      ++p;
      continue;
    }
    if (!std::strchr(" %.,0123456789+-()[]e", c)) return false;
  }
  return true;
}

// Cells that stand for "no value" and do not decide a column's alignment.
bool IsPlaceholder(const std::string& s) {
  return s.empty() || s == "-" || s == "n/a" || s == "NA" || s == "nan" || s == "\u2014" ||
         s == "\u2013";
}

std::string Slug(const std::string& title) {
  std::string s;
  for (unsigned char c : title) {
    if (std::isalnum(c))
      s += char(std::tolower(c));
    else if (!s.empty() && s.back() != '-')
      s += '-';
  }
  while (!s.empty() && s.back() == '-') s.pop_back();
  if (s.empty()) s = "section";
  if (!std::isalpha(static_cast<unsigned char>(s[0]))) s = "s-" + s;
  return s;
}

bool ValidId(const std::string& id) {
  if (id.empty() || !std::isalpha(static_cast<unsigned char>(id[0]))) return false;
  for (unsigned char c : id)
    if (!std::isalnum(c) && c != '-' && c != '_') return false;
  return true;
}

std::string CheckedUrl(const std::string& path, const std::string& what) {
  try {
    return RelativeUrl(path);
  } catch (const core::Error& e) {
    MUVLA_FAIL("report: {}: {}", what, e.what());
  }
}

void Table(std::string* out, const ReportTable& table, const std::string& where) {
  for (size_t r = 0; r < table.rows.size(); ++r) {
    MUVLA_CHECK(table.header.empty() || table.rows[r].size() == table.header.size(),
                "report: {} table '{}': row {} has {} cells, the header {}", where, table.caption,
                r, table.rows[r].size(), table.header.size());
  }
  // a column is right-aligned (header included) when its cells are numbers or placeholders
  size_t ncols = table.header.size();
  for (const auto& row : table.rows) ncols = std::max(ncols, row.size());
  std::vector<bool> numeric(ncols, false);
  for (size_t c = 0; c < ncols; ++c) {
    bool any = false, all = true;
    for (const auto& row : table.rows) {
      if (c >= row.size() || IsPlaceholder(row[c])) continue;
      any = true;
      all = all && LooksNumeric(row[c]);
    }
    numeric[c] = any && all;
  }
  auto cell_open = [&](const char* tag, size_t c) {
    return fmt::format("<{}{}>", tag, numeric[c] ? " class=\"num\"" : "");
  };
  *out += "<div class=\"table-wrap\"><table class=\"data\">";
  if (!table.caption.empty()) *out += "<caption>" + Paragraph(table.caption) + "</caption>";
  if (!table.header.empty()) {
    *out += "<thead><tr>";
    for (size_t c = 0; c < table.header.size(); ++c)
      *out += cell_open("th", c) + Esc(table.header[c]) + "</th>";
    *out += "</tr></thead>";
  }
  *out += "<tbody>";
  for (const std::vector<std::string>& row : table.rows) {
    *out += "<tr>";
    for (size_t c = 0; c < row.size(); ++c)
      *out += cell_open("td", c) + Paragraph(row[c]) + "</td>";
    *out += "</tr>\n";
  }
  *out += "</tbody></table></div>\n";
}

void Figure(std::string* out, const ReportFigure& fig, const std::string& where) {
  const int kinds = !fig.svg.empty() + !fig.image.empty() + !fig.video.empty();
  MUVLA_CHECK(kinds == 1, "report: {}: a figure needs exactly one of svg, image, video (has {})",
              where, kinds);
  *out += "<figure class=\"figure\">";
  if (!fig.svg.empty()) {
    const size_t b = fig.svg.find_first_not_of(" \t\r\n");
    const size_t e = fig.svg.find_last_not_of(" \t\r\n");
    MUVLA_CHECK(b != std::string::npos && fig.svg.compare(b, 4, "<svg") == 0 && e >= 5 &&
                    fig.svg.compare(e - 5, 6, "</svg>") == 0,
                "report: {}: the svg is not one <svg>...</svg> element", where);
    *out += fig.svg.substr(b, e + 1 - b);
  } else if (!fig.image.empty()) {
    const std::string url = Esc(CheckedUrl(fig.image, where + " image"));
    *out += fmt::format("<img src=\"{}\" alt=\"{}\">", url,
                        Esc(fig.caption.empty() ? fig.image : fig.caption));
  } else {
    const std::string url = Esc(CheckedUrl(fig.video, where + " video"));
    const std::string poster =
        fig.poster.empty() ? "" : " poster=\"" + Esc(CheckedUrl(fig.poster, where + " poster")) + "\"";
    *out += fmt::format(
        "<video controls muted loop playsinline preload=\"metadata\"{2} src=\"{0}\">"
        "<a href=\"{0}\">{1}</a></video>",
        url, Esc(fig.video), poster);
  }
  if (!fig.caption.empty()) *out += "<figcaption>" + Paragraph(fig.caption) + "</figcaption>";
  *out += "</figure>\n";
}

}  // namespace

std::string RelativeUrl(const std::string& path) {
  MUVLA_CHECK(!path.empty(),
              "empty path (a figure or data file needs a path relative to the "
              "report)");
  MUVLA_CHECK(path[0] != '/', "path '{}' is absolute; use a path relative to the report", path);
  MUVLA_CHECK(path.find('\\') == std::string::npos,
              "path '{}' contains a backslash; use '/' between directories", path);
  const size_t colon = path.find(':');
  const size_t slash = path.find('/');
  MUVLA_CHECK(colon == std::string::npos || (slash != std::string::npos && slash < colon),
              "path '{}' is absolute (a URL scheme or drive before ':'); use a path relative to "
              "the report",
              path);
  for (unsigned char c : path)
    MUVLA_CHECK(c >= 0x20 && c != 0x7F, "path '{}' contains a control character", path);
  size_t start = 0;
  while (start <= path.size()) {
    size_t end = path.find('/', start);
    if (end == std::string::npos) end = path.size();
    MUVLA_CHECK(path.substr(start, end - start) != "..",
                "path '{}' contains '..'; the report may only refer to files below its directory",
                path);
    start = end + 1;
  }
  std::string url;
  for (unsigned char c : path) {
    if (std::isalnum(c) || std::strchr("._~/-", c))
      url += char(c);
    else
      url += fmt::format("%{:02X}", c);
  }
  return url;
}

std::string RenderReportHtml(const Report& report) {
  const std::string title = report.title.empty() ? "muvla report" : report.title;
  // resolve the section ids first: the table of contents needs them
  std::vector<std::string> ids;
  std::set<std::string> used;
  for (const ReportSection& s : report.sections) {
    MUVLA_CHECK(s.id.empty() || ValidId(s.id),
                "report: section id '{}' (section '{}') must match [A-Za-z][A-Za-z0-9_-]*", s.id,
                s.title);
    std::string id = s.id;
    if (id.empty()) {
      const std::string base = Slug(s.title);
      id = base;
      for (int k = 2; used.count(id); ++k) id = fmt::format("{}-{}", base, k);
    }
    MUVLA_CHECK(!used.count(id), "report: section id '{}' is used twice", id);
    used.insert(id);
    ids.push_back(id);
  }

  std::string out;
  out += "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n";
  out += "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n";
  out += "<title>" + Esc(title) + "</title>\n<style>" + std::string(kCss) + "</style>\n";
  out += "</head>\n<body>\n<div class=\"page\">\n<header>\n<h1>" + Esc(title) + "</h1>\n";
  if (!report.meta.empty()) {
    out += "<table class=\"meta\">";
    for (const auto& [key, value] : report.meta)
      out += "<tr><th>" + Esc(key) + "</th><td>" + Paragraph(value) + "</td></tr>";
    out += "</table>\n";
  }
  out += "</header>\n";
  if (!report.sections.empty()) {
    out += "<nav class=\"toc\"><h2>Contents</h2><ol>";
    for (size_t i = 0; i < report.sections.size(); ++i)
      out += fmt::format("<li><a href=\"#{}\">{}</a></li>", ids[i], Esc(report.sections[i].title));
    out += "</ol></nav>\n";
  }
  out += "<main>\n";
  for (size_t i = 0; i < report.sections.size(); ++i) {
    const ReportSection& s = report.sections[i];
    const std::string where = fmt::format("section '{}'", ids[i]);
    out += fmt::format("<section id=\"{}\">\n<h2>{}</h2>\n", ids[i], Esc(s.title));
    for (const std::string& p : s.paragraphs) out += "<p>" + Paragraph(p) + "</p>\n";
    if (!s.command.empty()) out += "<pre><code>" + Esc(s.command) + "</code></pre>\n";
    if (!s.figures.empty()) {
      out += "<div class=\"figures\">\n";
      for (size_t f = 0; f < s.figures.size(); ++f)
        Figure(&out, s.figures[f], fmt::format("{} figure {}", where, f + 1));
      out += "</div>\n";
    }
    for (const ReportTable& t : s.tables) Table(&out, t, where);
    if (!s.data_files.empty()) {
      out += "<p class=\"data-files\">Data: ";
      for (size_t d = 0; d < s.data_files.size(); ++d) {
        const std::string url = CheckedUrl(s.data_files[d], where + " data file");
        out +=
            fmt::format("{}<a href=\"{}\">{}</a>", d ? ", " : "", Esc(url), Esc(s.data_files[d]));
      }
      out += "</p>\n";
    }
    out += "</section>\n";
  }
  out +=
      "</main>\n<footer>Written by muvla diagnose. Self-contained: open it offline; the "
      "linked files sit next to it.</footer>\n</div>\n</body>\n</html>\n";
  return out;
}

void WriteReport(const std::string& path, const Report& report) {
  core::WriteFileAtomic(path, RenderReportHtml(report));
}

namespace {

size_t CodePoints(const std::string& s) {
  size_t n = 0;
  for (unsigned char c : s) n += (c & 0xC0) != 0x80 ? 1 : 0;
  return n;
}

}  // namespace

std::string RenderReportText(const Report& report) {
  std::string out = report.title + "\n";
  for (const auto& [key, value] : report.meta) out += "  " + key + ": " + value + "\n";
  for (const ReportSection& s : report.sections) {
    out += "\n## " + s.title + "\n";
    for (const ReportTable& t : s.tables) {
      if (!t.caption.empty()) out += t.caption + "\n";
      std::vector<size_t> width(t.header.size(), 0);
      auto widen = [&](const std::vector<std::string>& row) {
        if (width.size() < row.size()) width.resize(row.size(), 0);
        for (size_t i = 0; i < row.size(); ++i) width[i] = std::max(width[i], CodePoints(row[i]));
      };
      widen(t.header);
      for (const auto& r : t.rows) widen(r);
      auto line = [&](const std::vector<std::string>& row) {
        std::string l;
        for (size_t i = 0; i < row.size(); ++i)
          l += (i ? "  " : "  ") + row[i] + std::string(width[i] - CodePoints(row[i]), ' ');
        while (!l.empty() && l.back() == ' ') l.pop_back();
        return l + "\n";
      };
      if (!t.header.empty()) out += line(t.header);
      for (const auto& r : t.rows) out += line(r);
    }
  }
  return out;
}

}  // namespace muvla::diag
