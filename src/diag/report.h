// The diagnostics report (`muvla diagnose`): one self-contained HTML page.
//
// Contract of RenderReportHtml:
//  - Readable offline: inline CSS only; no JavaScript, external fonts, stylesheets or scripts.
//    Figures are inline SVG (diag/svg.h), or PNG / mp4 files referenced by relative path.
//  - Layout: the title and a metadata table, a table of contents linking to every section's
//    id, then the sections in order, each with its paragraphs, the shell command that produced
//    it (<pre><code>), its figures (responsive: max-width 100%), tables and data-file links.
//  - Every caller string is HTML-escaped; in a paragraph, text between backticks is shown as
//    <code>. Table cells that parse as numbers are right-aligned.
//  - Paths (image, video, data_files) must be relative: an empty or absolute path (leading
//    '/', a URL scheme or drive such as "http:" / "C:"), a ".." component, a backslash or a
//    control character throws core::Error naming the path. Other characters outside
//    [A-Za-z0-9._~/-] are percent-encoded in the link.
//  - Section ids: empty = derived from the title ("memory-dynamics", made unique with "-2",
//    ...); given ids must match [A-Za-z][A-Za-z0-9_-]* and be unique (core::Error otherwise).
//  - Each figure sets exactly one of svg / image / video (core::Error otherwise); an svg must
//    be one root <svg ...> element. Figures sit in <figure class="figure">, so a checker can
//    find them (test/diag/check_report.py).
//  - Deterministic: the same report gives the same bytes.
#pragma once

#include <string>
#include <utility>
#include <vector>

namespace muvla::diag {

struct ReportTable {
  std::string caption;
  std::vector<std::string> header;             // empty = no header row
  std::vector<std::vector<std::string>> rows;  // each as long as the header (when there is one)
};

struct ReportFigure {
  std::string svg;    // an inline SVG figure (diag/svg.h), or
  std::string image;  // a PNG path relative to the report, or
  std::string video;  // an mp4 path relative to the report (<video controls muted loop>)
  std::string caption;
  std::string poster;  // with video: an optional PNG shown before it plays (relative path)
};

// A figure of each kind.
inline ReportFigure SvgFigure(std::string svg, std::string caption) {
  ReportFigure f;
  f.svg = std::move(svg);
  f.caption = std::move(caption);
  return f;
}
inline ReportFigure VideoFigure(std::string video, std::string caption, std::string poster = "") {
  ReportFigure f;
  f.video = std::move(video);
  f.caption = std::move(caption);
  f.poster = std::move(poster);
  return f;
}

struct ReportSection {
  std::string id;  // anchor; empty = derived from the title
  std::string title;
  std::vector<std::string> paragraphs;
  std::string command;  // the shell command that produced the section (empty = none)
  std::vector<ReportFigure> figures;
  std::vector<ReportTable> tables;
  std::vector<std::string> data_files;  // relative links to the CSV / JSON behind the figures
};

struct Report {
  std::string title;
  std::vector<std::pair<std::string, std::string>> meta;  // shown as a key / value table
  std::vector<ReportSection> sections;
};

std::string RenderReportHtml(const Report& report);
// Renders and writes the report atomically (core::WriteFileAtomic).
void WriteReport(const std::string& path, const Report& report);
// The report's words and numbers as plain text (for a terminal and report.txt): the title, the
// meta lines, and per section its title and every table, columns padded to their widest cell
// (counted in UTF-8 code points); figures are left out.
std::string RenderReportText(const Report& report);

// The URL-safe form of relative path `path` for a src / href attribute (not yet
// HTML-escaped); throws core::Error naming the path as described above.
std::string RelativeUrl(const std::string& path);

}  // namespace muvla::diag
