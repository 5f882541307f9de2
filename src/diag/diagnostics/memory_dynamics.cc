// Memory dynamics (the paper's §"Representation dynamics", Figure "cosine dynamics" and the
// appendix's four-panel cards): per step of an episode, 1 − cos(M_t, M_{t−1}) overall and per
// memory token, and the tokens' norms. M_t is the memory written at step t (after reading
// o_t), M_{−1} = M_init. Averaged over the baseline episodes aligned to each phase change
// (relative steps −4 … +8), and one successful episode shown in full.
#include <algorithm>
#include <cmath>
#include <map>

#include <fmt/format.h>

#include "diag/diagnostics/diagnostics.h"

namespace muvla::diag {

namespace {

constexpr int kBefore = 4, kAfter = 8;

struct EpisodeDynamics {
  std::vector<double> overall;              // per step
  std::vector<std::vector<double>> tokens;  // per step, per token
  std::vector<std::vector<double>> norms;   // per step, per token
};

EpisodeDynamics Dynamics(const EpisodeTrace& e) {
  EpisodeDynamics d;
  torch::Tensor prev = e.steps.at(0).memory_in;
  for (const StepTrace& s : e.steps) {
    const torch::Tensor& cur = s.memory_out;
    d.overall.push_back(CosineDistance(cur, prev));
    std::vector<double> tok, nrm;
    for (int64_t k = 0; k < cur.size(0); ++k) {
      tok.push_back(CosineDistance(cur[k], prev[k]));
      nrm.push_back(cur[k].norm().item<double>());
    }
    d.tokens.push_back(tok);
    d.norms.push_back(nrm);
    prev = cur;
  }
  return d;
}

double Mean(const std::vector<double>& v) {
  if (v.empty()) return std::nan("");
  double s = 0;
  for (double x : v) s += x;
  return s / double(v.size());
}

double Sd(const std::vector<double>& v) {
  if (v.size() < 2) return std::nan("");
  const double m = Mean(v);
  double s = 0;
  for (double x : v) s += (x - m) * (x - m);
  return std::sqrt(s / double(v.size() - 1));
}

nlohmann::json RunOne(const std::vector<EpisodeTrace>& traces, int m) {
  nlohmann::json out;
  // the example: the first successful episode (else the first)
  size_t ex = 0;
  for (size_t i = 0; i < traces.size(); ++i)
    if (traces[i].record.success_once) { ex = i; break; }
  const EpisodeDynamics d = Dynamics(traces[ex]);
  std::vector<std::string> phases;
  for (const StepTrace& s : traces[ex].steps) phases.push_back(s.phase);
  out["example"] = {{"episode", ex}, {"seed", traces[ex].record.seed},
                    {"success", traces[ex].record.success_once}, {"phase", phases},
                    {"overall", d.overall}, {"tokens", d.tokens}, {"norms", d.norms}};
  // aligned to each phase change (by its order: the first change, the second...)
  std::map<std::string, std::vector<std::vector<double>>> at;  // name -> per r: values
  std::map<std::string, std::vector<std::vector<std::vector<double>>>> at_tokens;
  std::vector<std::string> order;
  std::vector<double> elsewhere;
  std::vector<double> top_share;
  for (const EpisodeTrace& e : traces) {
    const EpisodeDynamics de = Dynamics(e);
    std::vector<std::string> names;
    const std::vector<int> changes = PhaseChanges(e, &names);
    std::vector<bool> near(de.overall.size(), false);
    for (size_t c = 0; c < changes.size(); ++c) {
      if (!at.count(names[c])) {
        order.push_back(names[c]);
        at[names[c]].assign(kBefore + kAfter + 1, {});
        at_tokens[names[c]].assign(kBefore + kAfter + 1, {});
      }
      for (int r = -kBefore; r <= kAfter; ++r) {
        const int t = changes[c] + r;
        if (t < 0 || t >= int(de.overall.size())) continue;
        at[names[c]][size_t(r + kBefore)].push_back(de.overall[size_t(t)]);
        at_tokens[names[c]][size_t(r + kBefore)].push_back(de.tokens[size_t(t)]);
      }
      near[size_t(changes[c])] = true;
      // concentration: the share of the per-token change carried by the top quarter of tokens
      std::vector<double> tok = de.tokens[size_t(changes[c])];
      std::sort(tok.rbegin(), tok.rend());
      double all = 0, top = 0;
      for (size_t k = 0; k < tok.size(); ++k) {
        all += tok[k];
        if (k < std::max<size_t>(1, tok.size() / 4)) top += tok[k];
      }
      if (all > 0) top_share.push_back(top / all);
    }
    for (size_t t = 1; t < de.overall.size(); ++t)
      if (!near[t]) elsewhere.push_back(de.overall[t]);
  }
  nlohmann::json aligned = nlohmann::json::array();
  for (const std::string& name : order) {
    std::vector<double> mean, sd;
    std::vector<int> n;
    std::vector<std::vector<double>> tokens_mean;
    for (size_t i = 0; i < at[name].size(); ++i) {
      mean.push_back(Mean(at[name][i]));
      sd.push_back(Sd(at[name][i]));
      n.push_back(int(at[name][i].size()));
      std::vector<double> tm(size_t(m), 0.0);
      for (const auto& v : at_tokens[name][i])
        for (int k = 0; k < m; ++k) tm[size_t(k)] += v[size_t(k)] / double(at_tokens[name][i].size());
      if (at_tokens[name][i].empty()) std::fill(tm.begin(), tm.end(), std::nan(""));
      tokens_mean.push_back(tm);
    }
    aligned.push_back({{"change", name}, {"r_from", -kBefore}, {"mean", mean}, {"sd", sd},
                       {"n", n}, {"tokens_mean", tokens_mean},
                       {"at_change", mean[size_t(kBefore)]}});
  }
  out["aligned"] = aligned;
  out["elsewhere_mean"] = Mean(elsewhere);
  out["top_quarter_share"] = Mean(top_share);
  out["episodes"] = traces.size();
  return out;
}

nlohmann::json Run(DiagnoseContext& ctx) {
  nlohmann::json out = nlohmann::json::object();
  for (size_t r = 0; r < ctx.runs().size(); ++r) {
    const int m = ctx.runs()[r].memory_tokens();
    for (const std::string& task : ctx.config().tasks) {
      const std::string key = Slug(ctx.runs()[r].label, task);
      if (m == 0) {
        out[key] = ctx.Tag(int(r), task);
        continue;
      }
      nlohmann::json j = ctx.Cached("memory_dynamics/" + key + ".json", [&] {
        nlohmann::json one = ctx.Tag(int(r), task);
        one.update(RunOne(ctx.Baseline(int(r), task), m));
        return one;
      });
      // the example episode's numbers as CSV: step, phase, overall, per-token 1-cos and norms
      std::vector<std::string> header{"t", "phase", "one_minus_cos"};
      for (int k = 0; k < m; ++k) header.push_back(fmt::format("token{}_one_minus_cos", k));
      for (int k = 0; k < m; ++k) header.push_back(fmt::format("token{}_norm", k));
      std::vector<std::vector<std::string>> rows;
      const auto& ex = j["example"];
      for (size_t t = 0; t < ex["overall"].size(); ++t) {
        std::vector<std::string> row{std::to_string(t), ex["phase"][t].get<std::string>(),
                                     fmt::format("{:.6g}", Number(ex["overall"][t]))};
        for (int k = 0; k < m; ++k) row.push_back(fmt::format("{:.6g}", Number(ex["tokens"][t][k])));
        for (int k = 0; k < m; ++k) row.push_back(fmt::format("{:.6g}", Number(ex["norms"][t][k])));
        rows.push_back(row);
      }
      ctx.WriteText("memory_dynamics/" + key + "_example.csv", Csv(header, rows));
      out[key] = j;
    }
  }
  return out;
}

ReportSection Section(const DiagnoseContext& ctx, const nlohmann::json& j) {
  ReportSection s;
  s.title = "Memory dynamics";
  s.paragraphs.push_back(
      "Per step, 1 − cos(M_t, M_{t−1}) between the memory written at step t and the one before "
      "(M_{−1} = M_init), overall (the m × D state flattened) and per memory token, and each "
      "token's L2 norm. The paper (RememberColor5, K = 2, m = 64) sees a spike at each phase "
      "change, concentrated in a few tokens. The example is the first successful baseline "
      "episode; the aligned curves average every baseline episode around each phase change.");
  ReportTable table;
  table.caption = "1 − cos(M_t, M_{t−1}) at each phase change (mean over episodes), against the "
                  "mean over the other steps; and the share of the per-token change that the "
                  "top quarter of the tokens carry at a change (1/4 if spread evenly).";
  table.header = {"run", "task", "change", "at the change", "other steps", "ratio",
                  "top-quarter share", "episodes"};
  for (auto it = j.begin(); it != j.end(); ++it) {
    const nlohmann::json& e = it.value();
    if (e.value("memory_tokens", 0) == 0) {
      table.rows.push_back({e["run"], ShortTask(e["task"]), "(m = 0: no memory)", "–", "–", "–",
                            "–", "–"});
      continue;
    }
    const double other = Number(e["elsewhere_mean"]);
    for (const auto& a : e["aligned"]) {
      const double at = Number(a["at_change"]);
      table.rows.push_back({e["run"], ShortTask(e["task"]), a["change"], Fixed(at, 4),
                            Fixed(other, 4), Fixed(at / other, 1),
                            Fixed(Number(e["top_quarter_share"]), 2),
                            std::to_string(e["episodes"].get<int>())});
    }
    const std::string key = it.key();
    const auto& ex = e["example"];
    const int m = e["memory_tokens"].get<int>();
    const size_t T = ex["overall"].size();
    EpisodeTrace shape;  // phases only, for the bands
    for (size_t t = 0; t < T; ++t) {
      StepTrace st;
      st.phase = ex["phase"][t].get<std::string>();
      shape.steps.push_back(st);
    }
    std::vector<double> xs(T);
    for (size_t t = 0; t < T; ++t) xs[t] = double(t);
    LinePlot cos;
    cos.title = fmt::format("{} on {}: 1 − cos(M_t, M_t−1), episode {} ({})", e["run"].get<std::string>(),
                            ShortTask(e["task"]), ex["episode"].get<int>(),
                            ex["success"].get<bool>() ? "success" : "failure");
    cos.x_label = "step t";
    cos.y_label = "1 − cos";
    cos.bands = PhaseBands(shape);
    LinePlot norms = cos;
    norms.title = fmt::format("{}: per-token L2 norm of M_t", e["run"].get<std::string>());
    norms.y_label = "‖M_t[k]‖";
    for (int k = 0; k < m; ++k) {
      LineSeries tok;
      tok.name = "token " + std::to_string(k);
      tok.x = xs;
      LineSeries nrm = tok;
      for (size_t t = 0; t < T; ++t) {
        tok.y.push_back(Number(ex["tokens"][t][k]));
        nrm.y.push_back(Number(ex["norms"][t][k]));
      }
      tok.colour = nrm.colour = "#8fb8e8";
      tok.opacity = nrm.opacity = 0.55;
      tok.width = nrm.width = 1.0;
      tok.legend = nrm.legend = k == 0;
      if (k == 0) tok.name = nrm.name = "each token";
      cos.series.push_back(tok);
      norms.series.push_back(nrm);
    }
    LineSeries mean;
    mean.name = "all tokens (flattened)";
    mean.x = xs;
    for (size_t t = 0; t < T; ++t) mean.y.push_back(Number(ex["overall"][t]));
    mean.colour = "#333333";
    mean.width = 2.4;
    mean.markers = true;
    cos.series.push_back(mean);
    s.figures.push_back(SvgFigure(RenderLinePlot(cos),
                         "Pale: each memory token; dark: the whole state. Shading: the phases."));
    s.figures.push_back(SvgFigure(RenderLinePlot(norms), "Each memory token's norm per step."));
    Heatmap hm;
    hm.title = fmt::format("{}: per-token 1 − cos (tokens × steps)", e["run"].get<std::string>());
    hm.x_label = "step t";
    hm.y_label = "memory token";
    hm.value_label = "1 − cos";
    hm.rows = m;
    hm.cols = int(T);
    for (int k = 0; k < m; ++k)
      for (size_t t = 0; t < T; ++t) hm.values.push_back(Number(ex["tokens"][t][k]));
    for (int c : PhaseChanges(shape)) hm.markers.push_back({double(c), shape.steps[size_t(c)].phase, "#ffffff"});
    s.figures.push_back(SvgFigure(RenderHeatmap(hm), "Which tokens change at which step."));
    s.data_files.push_back("memory_dynamics/" + key + ".json");
    s.data_files.push_back("memory_dynamics/" + key + "_example.csv");
  }
  // aligned curves, every run with memory, one line per (run, change)
  LinePlot al;
  al.title = "1 − cos(M_t, M_t−1) aligned to each phase change (mean ± sd over episodes)";
  al.x_label = "steps from the phase change";
  al.y_label = "1 − cos";
  int idx = 0, run_idx = 0;
  for (auto it = j.begin(); it != j.end(); ++it, ++run_idx) {
    const nlohmann::json& e = it.value();
    if (e.value("memory_tokens", 0) == 0) continue;
    int c = 0;
    for (const auto& a : e["aligned"]) {
      LineSeries ls;
      ls.name = Label(ctx, e) + " · " +
                a["change"].get<std::string>();
      const int from = a["r_from"].get<int>();
      for (size_t i = 0; i < a["mean"].size(); ++i) {
        ls.x.push_back(double(from + int(i)));
        ls.y.push_back(a["mean"][i].is_number() ? Number(a["mean"][i]) : std::nan(""));
        ls.band.push_back(a["sd"][i].is_number() ? Number(a["sd"][i]) : std::nan(""));
      }
      ls.colour = PaletteColour(idx++);
      ls.dashed = c++ > 0;
      ls.markers = true;
      al.series.push_back(ls);
    }
  }
  al.markers.push_back({0.0, "change", "#444444"});
  if (!al.series.empty())
    s.figures.push_back(SvgFigure(RenderLinePlot(al),
                         "Every baseline episode aligned at its phase changes (r = 0: the first "
                         "step of the new phase)."));
  s.tables.push_back(table);
  (void)ctx;
  return s;
}

}  // namespace

Diagnostic MemoryDynamicsDiagnostic() {
  return {"memory_dynamics", "Memory dynamics", Run, Section};
}

}  // namespace muvla::diag
