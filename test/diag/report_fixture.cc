// Writes a sample diagnostics report exercising every figure kind, for the headless-Chromium
// check (check_report.py, report_browser_test.sh) and for looking at the layout by eye.
//
//   usage: report_fixture OUT_DIR [--broken] [--video FILE.mp4]
//
// OUT_DIR/report.html with line plots, heatmaps (sequential and diverging), a grouped bar chart
// with error bars and reference marks, tables, a PNG (img/sheet.png) and data files (data/).
// --video copies FILE into OUT_DIR/videos/ and shows it. --broken adds two faults the checker
// must name: an image that does not exist (img/missing.png) and a figure with no data
// ("Empty figure"). Fixed synthetic data: the same arguments give the same files.
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "core/error.h"
#include "core/files.h"
#include "core/image.h"
#include "diag/report.h"
#include "diag/svg.h"
#include "eval/contact_sheet.h"

namespace {

using namespace muvla;

constexpr int kSteps = 25, kTokens = 64, kCueEnd = 3, kActStart = 18;

// Deterministic pseudo-random numbers in [0, 1).
struct Lcg {
  uint64_t s;
  double Next() {
    s = s * 6364136223846793005ull + 1442695040888963407ull;
    return double(s >> 11) / double(1ull << 53);
  }
};

// ‖Δh_t‖ of token k at step t: large while the cue is shown, decaying through the delay, a
// bump when acting starts.
double Update(int k, int t, Lcg* rng) {
  const double scale = 0.5 + 0.5 * std::sin(0.37 * k);
  double v = t < kCueEnd ? 0.9 : 0.9 * std::exp(-0.25 * (t - kCueEnd + 1));
  if (t >= kActStart) v += 0.35 * std::exp(-0.5 * (t - kActStart));
  return scale * v + 0.05 * rng->Next();
}

diag::ReportSection MemorySection(const std::string& dir) {
  Lcg rng{7};
  std::vector<std::vector<double>> u(kTokens, std::vector<double>(kSteps));
  for (int k = 0; k < kTokens; ++k)
    for (int t = 0; t < kSteps; ++t) u[k][t] = Update(k, t, &rng);

  diag::LinePlot lp;
  lp.title = "Memory update size per token";
  lp.x_label = "step t";
  lp.y_label = "||h_t - h_{t-1}|| / ||h_{t-1}||";
  lp.width = 720;
  lp.height = 380;
  std::vector<double> steps(kSteps), mean(kSteps, 0), sd(kSteps, 0);
  for (int t = 0; t < kSteps; ++t) steps[t] = t;
  for (int k = 0; k < kTokens; ++k) {
    diag::LineSeries s;
    s.name = fmt::format("token {}", k);
    s.x = steps;
    s.y = u[k];
    s.colour = "#7a9cc6";
    s.width = 1;
    s.opacity = 0.25;
    s.legend = false;
    lp.series.push_back(s);
    for (int t = 0; t < kSteps; ++t) mean[t] += u[k][t] / kTokens;
  }
  for (int k = 0; k < kTokens; ++k)
    for (int t = 0; t < kSteps; ++t) sd[t] += (u[k][t] - mean[t]) * (u[k][t] - mean[t]) / kTokens;
  for (double& v : sd) v = std::sqrt(v);
  diag::LineSeries m;
  m.name = "mean over 64 tokens (± 1 sd)";
  m.x = steps;
  m.y = mean;
  m.colour = "#0b3d91";
  m.width = 2.5;
  m.band = sd;
  lp.series.push_back(m);
  diag::LineSeries one_token = lp.series[5];
  one_token.name = "token 5";
  one_token.colour = "#d62728";
  one_token.opacity = 1;
  one_token.width = 1.5;
  one_token.dashed = true;
  one_token.legend = true;
  lp.series.push_back(one_token);
  lp.bands = {{0, double(kCueEnd), "#fbefc2", "cue"},
              {double(kActStart), double(kSteps - 1), "#dcefd9", "act"}};
  lp.markers = {{double(kCueEnd), "", "#996600"}};

  diag::Heatmap hm;
  hm.title = "Memory update per token and step";
  hm.x_label = "step t";
  hm.y_label = "memory token";
  hm.value_label = "relative update";
  hm.rows = kTokens;
  hm.cols = kSteps;
  hm.width = 720;
  hm.height = 420;
  for (int k = 0; k < kTokens; ++k)
    for (int t = 0; t < kSteps; ++t) hm.values.push_back(u[k][t]);
  hm.values[size_t(10) * kSteps + 12] = std::numeric_limits<double>::quiet_NaN();
  hm.markers = {{double(kCueEnd), "cue ends", "#222222"}, {double(kActStart), "act", "#222222"}};

  std::string csv = "token,step,update\n";
  for (int k = 0; k < kTokens; ++k)
    for (int t = 0; t < kSteps; ++t) csv += fmt::format("{},{},{:.6f}\n", k, t, u[k][t]);
  core::MakeDirs(dir + "/data");
  core::WriteFileAtomic(dir + "/data/memory_updates.csv", csv);

  diag::ReportSection s;
  s.id = "memory";
  s.title = "Memory dynamics";
  s.paragraphs = {
      "How much the recurrent memory h_t changes at each step, per memory token. The cue is "
      "shown for the first 3 steps; the policy acts from step 18.",
      "Recorded with `muvla diagnose --record` on 32 episodes; tokens sorted by index. "
      "Escaping check: <b>not bold</b> & \"quoted\"."};
  s.command =
      "muvla diagnose --run runs/rc3 --task RememberColor3-VLA-v0 --episodes 32 "
      "--out diag/rc3 --sections memory";
  s.figures = {{diag::RenderLinePlot(lp), "", "",
                "Pale lines: the 64 tokens; dark: their mean "
                "with ± 1 sd band; red dashed: one token.", ""},
               {diag::RenderHeatmap(hm), "", "",
                "The same data as a heatmap (one cell masked "
                "as NaN, drawn grey).", ""}};
  diag::ReportTable t;
  t.caption = "Mean update by phase";
  t.header = {"phase", "steps", "mean update", "sd"};
  auto phase_mean = [&](int a, int b) {
    double sum = 0;
    for (int k = 0; k < kTokens; ++k)
      for (int tt = a; tt < b; ++tt) sum += u[k][tt];
    return sum / (kTokens * (b - a));
  };
  t.rows = {{"cue", "0-2", fmt::format("{:.3f}", phase_mean(0, kCueEnd)), "0.21"},
            {"delay", "3-17", fmt::format("{:.3f}", phase_mean(kCueEnd, kActStart)), "0.09"},
            {"act", "18-24", fmt::format("{:.3f}", phase_mean(kActStart, kSteps)), "0.12"}};
  s.tables = {t};
  s.data_files = {"data/memory_updates.csv"};
  return s;
}

diag::ReportSection InterventionSection() {
  diag::BarChart bc;
  bc.title = "Success rate under memory interventions";
  bc.y_label = "success rate";
  bc.groups = {"RememberColor3", "RememberShape3", "RememberShapeAndColor5x3"};
  bc.width = 720;
  bc.value_labels = true;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  bc.series = {{"intact",
                "#1f77b4",
                {0.92, 0.85, 0.71},
                {0.86, 0.78, 0.63},
                {0.96, 0.91, 0.78},
                {0.95, 0.88, nan}},
               {"reset after cue",
                "#ff7f0e",
                {0.35, 0.31, 0.12},
                {0.27, 0.23, 0.07},
                {0.44, 0.40, 0.19},
                {}},
               {"shuffled tokens",
                "#2ca02c",
                {0.58, 0.49, 0.30},
                {0.49, 0.40, 0.22},
                {0.67, 0.58, 0.39},
                {}}};

  diag::Heatmap effect;
  effect.title = "Change in success rate when zeroing one token group";
  effect.x_label = "token group";
  effect.y_label = "task";
  effect.value_label = "delta SR";
  effect.rows = 3;
  effect.cols = 8;
  effect.colour_map = diag::ColourMap::kDiverging;
  effect.row_labels = {"RememberColor3", "RememberShape3", "RememberShapeAndColor5x3"};
  for (int c = 0; c < 8; ++c) effect.col_labels.push_back(fmt::format("g{}", c));
  effect.width = 720;
  effect.height = 260;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 8; ++c) effect.values.push_back(0.3 * std::sin(1.3 * c + r) - 0.05 * r);

  diag::ReportSection s;
  s.id = "interventions";
  s.title = "Interventions on the memory";
  s.paragraphs = {
      "Success rate (95% Wilson interval) with the memory intact, reset to h_0 after "
      "the cue, or with its tokens shuffled. Black dashes: the paper's numbers."};
  s.command = "muvla diagnose --run runs/rc3 --sections interventions --episodes 100";
  s.figures = {{diag::RenderBarChart(bc), "", "",
                "Grouped bars with error bars and reference "
                "marks.", ""},
               {diag::RenderHeatmap(effect), "", "", "Diverging colour map, symmetric about 0.", ""}};
  diag::ReportTable t;
  t.caption = "Success rates";
  t.header = {"task", "intact", "reset after cue", "shuffled tokens", "paper"};
  t.rows = {{"RememberColor3", "0.92 [0.86, 0.96]", "0.35", "0.58", "0.95"},
            {"RememberShape3", "0.85 [0.78, 0.91]", "0.31", "0.49", "0.88"},
            {"RememberShapeAndColor5x3", "0.71 [0.63, 0.78]", "0.12", "0.30", "n/a"}};
  s.tables = {t};
  return s;
}

diag::ReportSection SweepSection() {
  diag::LinePlot lp;
  lp.title = "Success rate vs delay length";
  lp.x_label = "delay (steps)";
  lp.y_label = "success rate";
  lp.y_min = 0;
  lp.y_max = 1;
  const std::vector<double> delays = {2, 4, 8, 12, 16, 24};
  lp.series = {
      {"with memory",
       delays,
       {0.97, 0.95, 0.9, 0.84, 0.77, 0.66},
       "",
       2,
       1,
       false,
       true,
       true,
       {0.02, 0.03, 0.04, 0.05, 0.05, 0.06}},
      {"no memory", delays, {0.62, 0.45, 0.38, 0.35, 0.34, 0.33}, "", 2, 1, false, true, true, {}},
      {"chance (1/3)", {2, 24}, {1.0 / 3, 1.0 / 3}, "#777777", 1.2, 1, true, true, false, {}}};
  diag::ReportSection s;
  s.id = "sweeps";
  s.title = "Sweeps";
  s.paragraphs = {"Few x values: markers on every point."};
  s.command = "muvla diagnose --sections sweeps --param delay=2,4,8,12,16,24";
  s.figures = {{diag::RenderLinePlot(lp), "", "",
                "Success rate against the delay between cue "
                "and action.", ""}};
  return s;
}

diag::ReportSection EpisodeSection(const std::string& dir, const std::string& video, bool broken) {
  // a stand-in for a contact sheet: coloured tiles with labels
  core::Image img(120, 480, 3);
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) {
      uint8_t* p = img.at(y, x);
      const int tile = x / 120;
      p[0] = uint8_t(40 + 50 * tile + y / 4);
      p[1] = uint8_t(60 + (x % 120));
      p[2] = uint8_t(150 - 30 * tile);
    }
  const uint8_t white[3] = {255, 255, 255};
  const char* phases[] = {"CUE", "EMPTY", "EMPTY", "ACT"};
  for (int tile = 0; tile < 4; ++tile)
    eval::DrawText(&img, tile * 120 + 6, 6, fmt::format("T{} {}", tile * 6, phases[tile]), 2,
                   white);
  core::MakeDirs(dir + "/img");
  core::WritePng(dir + "/img/sheet.png", img);

  diag::ReportSection s;
  s.id = "episode";
  s.title = "One episode";
  s.paragraphs = {"What the policy saw at steps 0, 6, 12 and 18."};
  s.figures = {{"", "img/sheet.png", "", "Contact sheet (PNG).", ""}};
  if (!video.empty()) {
    core::MakeDirs(dir + "/videos");
    core::WriteFileAtomic(dir + "/videos/episode.mp4", core::ReadFile(video));
    s.figures.push_back({"", "", "videos/episode.mp4", "The episode as a video.", ""});
  }
  if (broken) {
    s.figures.push_back({"", "img/missing.png", "", "An image that was never written.", ""});
    diag::LinePlot empty;
    empty.title = "Empty figure";
    diag::LineSeries nothing;
    nothing.name = "nothing";
    nothing.x = {0, 1, 2};
    nothing.y = {std::nan(""), std::nan(""), std::nan("")};
    empty.series = {nothing};
    s.figures.push_back({diag::RenderLinePlot(empty), "", "", "A figure without data.", ""});
  }
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  std::string out, video;
  bool broken = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--broken")
      broken = true;
    else if (a == "--video" && i + 1 < argc)
      video = argv[++i];
    else if (!a.empty() && a[0] != '-' && out.empty())
      out = a;
    else {
      std::fprintf(stderr, "usage: report_fixture OUT_DIR [--broken] [--video FILE.mp4]\n");
      return 2;
    }
  }
  if (out.empty()) {
    std::fprintf(stderr, "usage: report_fixture OUT_DIR [--broken] [--video FILE.mp4]\n");
    return 2;
  }
  try {
    core::MakeDirs(out);
    diag::Report report;
    report.title = broken ? "Diagnostics fixture (broken)" : "Diagnostics fixture";
    report.meta = {{"run", "runs/rc3 (fixture data, not a real policy)"},
                   {"checkpoint", "`step_20000.ckpt` sha256 0f3c…9a"},
                   {"task", "RememberColor3-VLA-v0"},
                   {"episodes", "32"}};
    report.sections = {MemorySection(out), InterventionSection(), SweepSection(),
                       EpisodeSection(out, video, broken)};
    diag::WriteReport(out + "/report.html", report);
    std::printf("wrote %s/report.html\n", out.c_str());
  } catch (const core::Error& e) {
    std::fprintf(stderr, "report_fixture: %s\n", e.what());
    return 1;
  }
  return 0;
}
