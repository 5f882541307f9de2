// The HTML report: table of contents and sections, escaping, figure kinds, relative-path rules
// (absolute and ".." rejected naming the path, odd characters percent-encoded), ids, atomic
// write.
#include "diag/report.h"

#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "../common/temp_dir.h"
#include "core/error.h"
#include "core/files.h"
#include "diag/svg.h"

namespace muvla::diag {
namespace {

size_t Count(const std::string& s, const std::string& what) {
  size_t n = 0;
  for (size_t p = s.find(what); p != std::string::npos; p = s.find(what, p + 1)) ++n;
  return n;
}

std::string SmallPlot() {
  LinePlot p;
  p.title = "plot";
  LineSeries s;
  s.name = "s";
  s.x = {0, 1};
  s.y = {0, 1};
  p.series = {s};
  return RenderLinePlot(p);
}

Report Sample() {
  Report r;
  r.title = "Report <T&>";
  r.meta = {{"checkpoint", "runs/a & b"}, {"task", "RememberColor3-VLA-v0"}};
  ReportSection a;
  a.id = "memory";
  a.title = "Memory <dynamics>";
  a.paragraphs = {"Uses `muvla diagnose` & <b>stuff</b>.", "odd ` backtick"};
  a.command = "muvla diagnose --out \"d\" < in > out";
  a.figures = {{SmallPlot(), "", "", "caption <1>", ""},
               {"", "img/my sheet#1.png", "", "a PNG", ""},
               {"", "", "videos/ep.mp4", "a video", "img/my sheet#1.png"}};
  ReportTable t;
  t.caption = "Table <x>";
  t.header = {"task", "SR", "CI"};
  t.rows = {{"RememberColor3", "0.92", "0.86 ± 0.04"}, {"<evil>", "n/a", "12%"}};
  a.tables = {t};
  a.data_files = {"data/memory.csv"};
  ReportSection b;
  b.title = "Linear probes: 2 targets";  // id derived from the title
  ReportSection c;
  c.title = "Linear probes: 2 targets";  // same title: a unique id
  r.sections = {a, b, c};
  return r;
}

TEST(Report, SectionsTocAndEscaping) {
  const std::string html = RenderReportHtml(Sample());
  EXPECT_EQ(html.rfind("<!DOCTYPE html>", 0), 0u);
  EXPECT_NE(html.find("<title>Report &lt;T&amp;&gt;</title>"), std::string::npos);
  EXPECT_NE(html.find("<h1>Report &lt;T&amp;&gt;</h1>"), std::string::npos);
  EXPECT_NE(html.find("<td>runs/a &amp; b</td>"), std::string::npos);
  // table of contents → section ids
  EXPECT_NE(html.find("<nav class=\"toc\">"), std::string::npos);
  for (const std::string& id :
       std::vector<std::string>{"memory", "linear-probes-2-targets", "linear-probes-2-targets-2"}) {
    EXPECT_NE(html.find("<a href=\"#" + id + "\">"), std::string::npos) << id;
    EXPECT_NE(html.find("<section id=\"" + id + "\">"), std::string::npos) << id;
  }
  EXPECT_NE(html.find("<h2>Memory &lt;dynamics&gt;</h2>"), std::string::npos);
  EXPECT_NE(html.find("<p>Uses <code>muvla diagnose</code> &amp; &lt;b&gt;stuff&lt;/b&gt;.</p>"),
            std::string::npos);
  EXPECT_NE(html.find("<p>odd ` backtick</p>"), std::string::npos);
  EXPECT_NE(
      html.find("<pre><code>muvla diagnose --out &quot;d&quot; &lt; in &gt; out</code></pre>"),
      std::string::npos);
  // figures: inline svg, img with a percent-encoded path, video
  EXPECT_EQ(Count(html, "<figure class=\"figure\">"), 3u);
  EXPECT_NE(html.find("<figure class=\"figure\"><svg xmlns="), std::string::npos);
  EXPECT_NE(html.find("<figcaption>caption &lt;1&gt;</figcaption>"), std::string::npos);
  EXPECT_NE(html.find("<img src=\"img/my%20sheet%231.png\" alt=\"a PNG\">"), std::string::npos);
  EXPECT_NE(html.find("<video controls muted loop playsinline preload=\"metadata\" "
                      "poster=\"img/my%20sheet%231.png\" src=\"videos/ep.mp4\">"),
            std::string::npos);
  // tables: escaped, numbers right-aligned
  EXPECT_NE(html.find("<caption>Table &lt;x&gt;</caption>"), std::string::npos);
  EXPECT_NE(html.find("<td class=\"num\">0.92</td>"), std::string::npos);
  EXPECT_NE(html.find("<td class=\"num\">0.86 ± 0.04</td>"), std::string::npos);
  EXPECT_NE(html.find("<td class=\"num\">12%</td>"), std::string::npos);
  EXPECT_NE(html.find("<td>&lt;evil&gt;</td>"), std::string::npos);
  EXPECT_NE(html.find("<td class=\"num\">n/a</td>"), std::string::npos);  // a numeric column
  EXPECT_NE(html.find("<th>task</th><th class=\"num\">SR</th><th class=\"num\">CI</th>"),
            std::string::npos);
  EXPECT_NE(html.find("<a href=\"data/memory.csv\">data/memory.csv</a>"), std::string::npos);
  // self-contained: inline CSS, no scripts, nothing fetched from elsewhere
  EXPECT_NE(html.find("<style>"), std::string::npos);
  for (const char* bad :
       {"<script", "<link", "@import", "src=\"http", "href=\"http", "url(http", "<b>"})
    EXPECT_EQ(html.find(bad), std::string::npos) << bad;
  EXPECT_EQ(html, RenderReportHtml(Sample()));  // deterministic
}

void ExpectRejected(Report r, const std::string& path) {
  try {
    RenderReportHtml(r);
    ADD_FAILURE() << "path '" << path << "' accepted";
  } catch (const core::Error& e) {
    EXPECT_NE(std::string(e.what()).find("'" + path + "'"), std::string::npos)
        << "error does not name the path: " << e.what();
  }
}

TEST(Report, AbsoluteAndParentPathsRejectedNamingThem) {
  const std::vector<std::string> bad_paths = {
      "/tmp/a.png",    "../a.png", "img/../../a.png", "img/..",  "http://example.com/a.png",
      "file:///x.png", "C:/a.png", "img\\a.png",      "a\nb.png"};
  for (const std::string& path : bad_paths) {
    Report img;
    ReportSection s;
    s.title = "s";
    s.figures = {{"", path, "", "", ""}};
    img.sections = {s};
    ExpectRejected(img, path);
    Report vid = img;
    vid.sections[0].figures = {{"", "", path, "", ""}};
    ExpectRejected(vid, path);
    Report data = img;
    data.sections[0].figures.clear();
    data.sections[0].data_files = {path};
    ExpectRejected(data, path);
  }
  EXPECT_THROW(RelativeUrl(""), core::Error);
  // fine: below the report, dots inside names, odd characters encoded
  EXPECT_EQ(RelativeUrl("img/a..b.png"), "img/a..b.png");
  EXPECT_EQ(RelativeUrl("./img/x.png"), "./img/x.png");
  EXPECT_EQ(RelativeUrl("a b/c?d#e%f\"g<h'.png"), "a%20b/c%3Fd%23e%25f%22g%3Ch%27.png");
  EXPECT_EQ(RelativeUrl("t/é.png"), "t/%C3%A9.png");
  EXPECT_EQ(RelativeUrl("a/b:c.png"), "a/b%3Ac.png");
}

TEST(Report, FiguresIdsAndTablesValidated) {
  auto with_figure = [](const ReportFigure& f) {
    Report r;
    ReportSection s;
    s.title = "s";
    s.figures = {f};
    r.sections = {s};
    return r;
  };
  EXPECT_THROW(RenderReportHtml(with_figure({"", "", "", "nothing", ""})), core::Error);
  EXPECT_THROW(RenderReportHtml(with_figure({SmallPlot(), "a.png", "", "two", ""})), core::Error);
  EXPECT_THROW(RenderReportHtml(with_figure({"<div>not svg</div>", "", "", "", ""})), core::Error);
  EXPECT_NO_THROW(RenderReportHtml(with_figure({"\n" + SmallPlot() + "\n", "", "", "", ""})));

  Report r;
  ReportSection s;
  s.id = "dup";
  s.title = "a";
  r.sections = {s, s};
  EXPECT_THROW(RenderReportHtml(r), core::Error);
  r.sections = {s};
  r.sections[0].id = "has space";
  EXPECT_THROW(RenderReportHtml(r), core::Error);
  r.sections[0].id = "1abc";
  EXPECT_THROW(RenderReportHtml(r), core::Error);
  r.sections[0].id = "ok_id-2";
  EXPECT_NO_THROW(RenderReportHtml(r));
  r.sections[0].title = "2 digits first";
  r.sections[0].id = "";
  EXPECT_NE(RenderReportHtml(r).find("<section id=\"s-2-digits-first\">"), std::string::npos);

  ReportTable t;
  t.header = {"a", "b"};
  t.rows = {{"1", "2"}, {"only one"}};
  r.sections[0].tables = {t};
  EXPECT_THROW(RenderReportHtml(r), core::Error);
}

TEST(Report, WriteIsAtomicAndLeavesNoTempFiles) {
  const std::string dir = muvla::testing::ScratchDir("diag_report");
  const std::string path = dir + "/report.html";
  core::WriteFileAtomic(path, "old contents");
  WriteReport(path, Sample());
  EXPECT_EQ(core::ReadFile(path), RenderReportHtml(Sample()));
  std::vector<std::string> names;
  for (const auto& e : std::filesystem::directory_iterator(dir))
    names.push_back(e.path().filename().string());
  EXPECT_EQ(names, std::vector<std::string>{"report.html"});
  // a failed render writes nothing: the old report stays
  Report bad = Sample();
  bad.sections[0].figures[1].image = "/abs.png";
  EXPECT_THROW(WriteReport(path, bad), core::Error);
  EXPECT_EQ(core::ReadFile(path), RenderReportHtml(Sample()));
  EXPECT_THROW(WriteReport(dir + "/no/such/dir/report.html", Sample()), core::Error);
}

// The text form: title, meta, section titles, every table with its columns padded to the widest
// cell (code points, so "−" and "α" count once); no figure markup.
TEST(ReportTest, TextFormPadsTablesAndLeavesOutFigures) {
  Report r;
  r.title = "T";
  r.meta = {{"run", "k2"}};
  ReportSection s;
  s.title = "Interventions";
  s.figures = {SvgFigure("<svg data-marks=\"1\"></svg>", "a figure")};
  ReportTable t;
  t.caption = "SR";
  t.header = {"run", "α"};
  t.rows = {{"rc5-k2-ft", "0.99"}, {"m0", "−0.1"}};
  s.tables = {t};
  r.sections = {s};
  const std::string text = RenderReportText(r);
  EXPECT_EQ(text,
            "T\n  run: k2\n\n## Interventions\nSR\n"
            "  run        α\n"
            "  rc5-k2-ft  0.99\n"
            "  m0         −0.1\n")
      << text;
}

}  // namespace
}  // namespace muvla::diag
