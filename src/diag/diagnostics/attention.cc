// Attention rollout (the paper's §"Attention rollouts", residual factor 0.5, heads averaged):
// the share of what reaches the action read-out that comes from each token group (MEM: the
// memory M_t the step read; VIS, KP, PROPRIO, TEXT), per step aligned to the reveal (the first
// step of phase "act"), and the raw per-layer shares at the reveal, the decisive step of the
// cue-recall tasks (does it read the memory?). From the baseline episodes (diag/attention.h).
#include <cmath>

#include <fmt/format.h>

#include "diag/diagnostics/diagnostics.h"

namespace muvla::diag {

namespace {

constexpr int kBefore = 6, kAfter = 6;
const int kShown[] = {kMemory, kVis, kKeypoint, kProprio, kText, kAction};

// The step the curves align to: the reveal (else the first phase change, else 0).
int AlignStep(const EpisodeTrace& e) {
  const int reveal = RevealStep(e);
  if (reveal >= 0) return reveal;
  const std::vector<int> c = PhaseChanges(e);
  return c.empty() ? 0 : c.front();
}

nlohmann::json RunOne(const std::vector<EpisodeTrace>& traces, int layers) {
  const int R = kBefore + kAfter + 1;
  std::vector<std::vector<double>> roll_sum(size_t(R), std::vector<double>(kNumGroups, 0.0));
  std::vector<int> roll_n(size_t(R), 0);
  std::vector<std::vector<double>> raw_sum(size_t(layers), std::vector<double>(kNumGroups, 0.0));
  // per relative step and layer: the raw share of each group
  std::vector<std::vector<std::vector<double>>> raw_steps(
      size_t(R), std::vector<std::vector<double>>(size_t(layers), std::vector<double>(kNumGroups, 0.0)));
  std::vector<double> all_sum(kNumGroups, 0.0);
  int raw_n = 0, all_n = 0;
  for (const EpisodeTrace& e : traces) {
    const int reveal = AlignStep(e);
    for (const StepTrace& s : e.steps) {
      for (int g = 0; g < kNumGroups; ++g) all_sum[size_t(g)] += s.attention.rollout[size_t(g)];
      ++all_n;
      const int r = s.t - reveal;
      if (r >= -kBefore && r <= kAfter) {
        for (int g = 0; g < kNumGroups; ++g)
          roll_sum[size_t(r + kBefore)][size_t(g)] += s.attention.rollout[size_t(g)];
        for (int l = 0; l < layers; ++l)
          for (int g = 0; g < kNumGroups; ++g)
            raw_steps[size_t(r + kBefore)][size_t(l)][size_t(g)] += s.attention.raw.at(size_t(l))[size_t(g)];
        ++roll_n[size_t(r + kBefore)];
      }
      if (r == 0) {
        for (int l = 0; l < layers; ++l)
          for (int g = 0; g < kNumGroups; ++g)
            raw_sum[size_t(l)][size_t(g)] += s.attention.raw.at(size_t(l))[size_t(g)];
        ++raw_n;
      }
    }
  }
  nlohmann::json groups = nlohmann::json::array();
  for (int g = 0; g < kNumGroups; ++g) groups.push_back(TokenGroupName(g));
  nlohmann::json rollout = nlohmann::json::array(), raw = nlohmann::json::array();
  for (int i = 0; i < R; ++i) {
    nlohmann::json row = nlohmann::json::array();
    for (int g = 0; g < kNumGroups; ++g)
      row.push_back(roll_n[size_t(i)] ? roll_sum[size_t(i)][size_t(g)] / roll_n[size_t(i)] : std::nan(""));
    rollout.push_back(row);
  }
  for (int l = 0; l < layers; ++l) {
    nlohmann::json row = nlohmann::json::array();
    for (int g = 0; g < kNumGroups; ++g)
      row.push_back(raw_n ? raw_sum[size_t(l)][size_t(g)] / raw_n : std::nan(""));
    raw.push_back(row);
  }
  nlohmann::json raw_by_step = nlohmann::json::array();  // [r][layer][group]
  for (int i = 0; i < R; ++i) {
    nlohmann::json per_layer = nlohmann::json::array();
    for (int l = 0; l < layers; ++l) {
      nlohmann::json row = nlohmann::json::array();
      for (int g = 0; g < kNumGroups; ++g)
        row.push_back(roll_n[size_t(i)] ? raw_steps[size_t(i)][size_t(l)][size_t(g)] / roll_n[size_t(i)]
                                        : std::nan(""));
      per_layer.push_back(row);
    }
    raw_by_step.push_back(per_layer);
  }
  nlohmann::json all = nlohmann::json::array();
  for (int g = 0; g < kNumGroups; ++g) all.push_back(all_n ? all_sum[size_t(g)] / all_n : std::nan(""));
  return {{"groups", groups}, {"r_from", -kBefore}, {"rollout_by_step", rollout},
          {"steps_n", roll_n}, {"raw_at_reveal", raw}, {"reveal_n", raw_n},
          {"raw_by_step", raw_by_step},
          {"rollout_all_steps", all}, {"episodes", traces.size()}};
}

nlohmann::json Run(DiagnoseContext& ctx) {
  nlohmann::json out = nlohmann::json::object();
  for (size_t r = 0; r < ctx.runs().size(); ++r)
    for (const std::string& task : ctx.config().tasks) {
      const std::string key = Slug(ctx.runs()[r].label, task);
      out[key] = ctx.Cached("attention/" + key + ".json", [&] {
        nlohmann::json j = ctx.Tag(int(r), task);
        j.update(RunOne(ctx.Baseline(int(r), task),
                        ctx.runs()[r].policy->checkpoint().model_config.layers));
        return j;
      });
    }
  return out;
}

ReportSection Section(const DiagnoseContext& ctx, const nlohmann::json& j) {
  ReportSection s;
  s.title = "Attention rollout";
  s.paragraphs.push_back(
      "Which tokens the action read-out draws on. Rollout: R = Â_L ⋯ Â_1 with Â_l = 0.5 · A_l + "
      "0.5 · I (heads averaged, the paper's residual factor), read at the action rows and summed "
      "per group of input tokens; MEM is the memory M_t the step read. Raw: one layer's "
      "head-averaged attention of the action rows. r = 0 is the reveal, the first step of phase "
      "act, where the cue-recall tasks decide which candidate to reach for: without reading the "
      "memory there, the policy cannot know the cue.");
  ReportTable t;
  t.caption = "Rollout share of the action rows per input group: at the reveal (r = 0), and over "
              "every step. Raw MEM share per layer at the reveal.";
  t.header = {"run", "task", "MEM at reveal", "MEM all steps", "VIS+KP at reveal",
              "PROPRIO at reveal", "TEXT at reveal", "raw MEM by layer"};
  int series = 0;
  LinePlot mem;
  mem.title = "Rollout share of MEM in the action rows, aligned to the reveal";
  mem.x_label = "steps from the reveal (r = 0: first step of phase act)";
  mem.y_label = "share of the action rows' rollout";
  mem.markers.push_back({0.0, "reveal", "#444444"});
  for (auto it = j.begin(); it != j.end(); ++it) {
    const nlohmann::json& e = it.value();
    const int from = e["r_from"].get<int>();
    const size_t reveal = size_t(-from);
    const auto& at = e["rollout_by_step"][reveal];
    std::string raw;
    for (const auto& layer : e["raw_at_reveal"])
      raw += (raw.empty() ? "" : "/") + Fixed(Number(layer[kMemory]), 2);
    t.rows.push_back({e["run"], ShortTask(e["task"]), Fixed(Number(at[kMemory]), 3),
                      Fixed(Number(e["rollout_all_steps"][kMemory]), 3),
                      Fixed(Number(at[kVis]) + Number(at[kKeypoint]), 3), Fixed(Number(at[kProprio]), 3),
                      Fixed(Number(at[kText]), 3), raw});
    LineSeries ls;
    ls.name = Label(ctx, e);
    for (size_t i = 0; i < e["rollout_by_step"].size(); ++i) {
      ls.x.push_back(double(from + int(i)));
      ls.y.push_back(Number(e["rollout_by_step"][i][kMemory]));
    }
    ls.colour = PaletteColour(series++);
    ls.markers = true;
    mem.series.push_back(ls);

    // per-run: all groups by step, and raw per layer at the reveal
    LinePlot groups;
    groups.title = fmt::format("{}: rollout share per group", Label(ctx, e));
    groups.x_label = mem.x_label;
    groups.y_label = "share";
    groups.markers = mem.markers;
    int gi = 0;
    for (int g : kShown) {
      LineSeries gs;
      gs.name = TokenGroupName(g);
      for (size_t i = 0; i < e["rollout_by_step"].size(); ++i) {
        gs.x.push_back(double(from + int(i)));
        gs.y.push_back(Number(e["rollout_by_step"][i][g]));
      }
      gs.colour = PaletteColour(gi++);
      gs.markers = true;
      groups.series.push_back(gs);
    }
    s.figures.push_back(SvgFigure(RenderLinePlot(groups),
                         "Where the action rows' rollout comes from, step by step."));
    Heatmap hm;
    hm.title = fmt::format("{}: raw shares of the action rows at the reveal", Label(ctx, e));
    hm.x_label = "token group";
    hm.y_label = "layer";
    hm.value_label = "share";
    hm.rows = int(e["raw_at_reveal"].size());
    hm.cols = int(std::size(kShown));
    for (int l = 0; l < hm.rows; ++l) {
      hm.row_labels.push_back("layer " + std::to_string(l));
      for (int g : kShown) hm.values.push_back(Number(e["raw_at_reveal"][l][g]));
    }
    for (int g : kShown) hm.col_labels.push_back(TokenGroupName(g));
    hm.vmin = 0.0;
    hm.height = 260;
    s.figures.push_back(SvgFigure(RenderHeatmap(hm), "Raw per-layer shares at the reveal."));
    if (e.contains("raw_by_step") && e["memory_tokens"].get<int>() > 0) {
      Heatmap steps;
      steps.title = fmt::format("{}: raw MEM share of the action rows, layer × step", Label(ctx, e));
      steps.x_label = "steps from the reveal";
      steps.y_label = "layer";
      steps.value_label = "MEM share";
      steps.rows = hm.rows;
      steps.cols = int(e["raw_by_step"].size());
      for (int l = 0; l < steps.rows; ++l) {
        steps.row_labels.push_back("layer " + std::to_string(l));
        for (int i = 0; i < steps.cols; ++i) steps.values.push_back(Number(e["raw_by_step"][i][l][kMemory]));
      }
      for (int i = 0; i < steps.cols; ++i) steps.col_labels.push_back(std::to_string(from + i));
      steps.markers.push_back({double(-from), "reveal", "#ffffff"});
      steps.vmin = 0.0;
      steps.height = 260;
      s.figures.push_back(SvgFigure(RenderHeatmap(steps), "How much each layer's action rows read "
                                                          "the memory, step by step."));
    }
    s.data_files.push_back("attention/" + it.key() + ".json");
  }
  s.figures.insert(s.figures.begin(),
                   SvgFigure(RenderLinePlot(mem), "MEM's rollout share per step, every run."));
  s.tables.push_back(t);
  return s;
}

}  // namespace

Diagnostic AttentionDiagnostic() { return {"attention", "Attention rollout", Run, Section}; }

}  // namespace muvla::diag
