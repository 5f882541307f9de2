// Linear probe: can the cue be read linearly from the memory at each step? Per step relative to
// the reveal (r = −1: the memory written at the last empty step, when the cue has been hidden
// for empty_steps steps), a ridge classifier from the memory M_t (flattened, standardised) to
// the one-hot target, fit on the first two thirds of the episodes (λ by 3-fold
// cross-validation there) and scored on the last third: held-out accuracy against chance (the
// majority class of the held-out episodes). Generalises bench/probe_memory's first probe to
// every task that records a "target".
#include <algorithm>
#include <cmath>
#include <map>

#include <fmt/format.h>

#include "diag/diagnostics/diagnostics.h"
#include "diag/linear_probe.h"

namespace muvla::diag {

namespace {

constexpr int kBefore = 8, kAfter = 4;
const double kLambdas[] = {1.0, 10.0, 100.0, 1000.0, 10000.0};

// Accuracy of argmax(z w) against `labels` over rows [lo, hi).
double Accuracy(const torch::Tensor& z, const torch::Tensor& w, const std::vector<int>& labels,
                int64_t lo, int64_t hi) {
  if (hi <= lo) return std::nan("");
  torch::Tensor pred = z.slice(0, lo, hi).mm(w).argmax(1);
  int ok = 0;
  for (int64_t i = lo; i < hi; ++i) ok += pred[i - lo].item<int64_t>() == labels[size_t(i)] ? 1 : 0;
  return double(ok) / double(hi - lo);
}

// Held-out accuracy of the probe (features x (n, F), labels in [0, classes)): fit on the first
// `train` rows with λ chosen by 3-fold cross-validation among kLambdas.
std::pair<double, double> Probe(const torch::Tensor& x, const std::vector<int>& labels,
                                int classes, int64_t train) {
  const int64_t n = x.size(0);
  torch::Tensor y = torch::zeros({n, classes});
  for (int64_t i = 0; i < n; ++i) y[i][labels[size_t(i)]] = 1.0;
  double best = -1, best_lambda = kLambdas[0];
  for (double lambda : kLambdas) {
    double acc = 0;
    for (int f = 0; f < 3; ++f) {
      // fold f of the training rows held out: reorder so the fold comes last
      const int64_t a = train * f / 3, b = train * (f + 1) / 3;
      std::vector<int64_t> order;
      for (int64_t i = 0; i < train; ++i) if (i < a || i >= b) order.push_back(i);
      for (int64_t i = a; i < b; ++i) order.push_back(i);
      torch::Tensor idx = torch::tensor(order, torch::kLong);
      std::vector<int> lab;
      for (int64_t i : order) lab.push_back(labels[size_t(i)]);
      const int64_t fit = train - (b - a);
      torch::Tensor z = Standardise(x.index_select(0, idx), fit);
      torch::Tensor w = Ridge(z, y.index_select(0, idx), fit, lambda);
      acc += Accuracy(z, w, lab, fit, train) / 3;
    }
    if (acc > best) {
      best = acc;
      best_lambda = lambda;
    }
  }
  torch::Tensor z = Standardise(x, train);
  torch::Tensor w = Ridge(z, y, train, best_lambda);
  return {Accuracy(z, w, labels, train, n), best_lambda};
}

nlohmann::json RunOne(const std::vector<EpisodeTrace>& traces) {
  int classes = 0;
  for (const EpisodeTrace& e : traces)
    if (e.record.info.count("target")) classes = std::max(classes, int(e.record.info.at("target")) + 1);
  nlohmann::json steps = nlohmann::json::array();
  for (int r = -kBefore; r <= kAfter; ++r) {
    std::vector<torch::Tensor> feats;
    std::vector<int> labels;
    for (const EpisodeTrace& e : traces) {
      const int reveal = RevealStep(e);
      const int t = reveal + r;
      if (reveal < 0 || t < 0 || t >= int(e.steps.size()) || !e.record.info.count("target")) continue;
      feats.push_back(e.steps[size_t(t)].memory_out.flatten());
      labels.push_back(int(e.record.info.at("target")));
    }
    const int64_t n = int64_t(feats.size()), train = n * 2 / 3;
    nlohmann::json row = {{"r", r}, {"samples", n}};
    if (n >= 30 && classes >= 2) {
      const auto [acc, lambda] = Probe(torch::stack(feats).to(torch::kFloat32), labels, classes, train);
      std::map<int, int> counts;
      for (int64_t i = train; i < n; ++i) ++counts[labels[size_t(i)]];
      int majority = 0;
      for (const auto& [k, c] : counts) majority = std::max(majority, c);
      row["accuracy"] = acc;
      row["chance"] = double(majority) / double(n - train);
      row["lambda"] = lambda;
      row["held_out"] = n - train;
    }
    steps.push_back(row);
  }
  return {{"classes", classes}, {"steps", steps}, {"episodes", traces.size()}};
}

nlohmann::json Run(DiagnoseContext& ctx) {
  nlohmann::json out = nlohmann::json::object();
  for (size_t r = 0; r < ctx.runs().size(); ++r)
    for (const std::string& task : ctx.config().tasks) {
      const std::string key = Slug(ctx.runs()[r].label, task);
      if (ctx.runs()[r].memory_tokens() == 0) {
        out[key] = ctx.Tag(int(r), task);
        continue;
      }
      out[key] = ctx.Cached("linear_probe/" + key + ".json", [&] {
        const eval::RolloutConfig rc = ctx.Rollout(task);
        DiagOptions o;
        o.record_memory = true;
        auto traces = RunRecorded(rc, ctx.Policy(int(r), 1), o, ctx.Seeds(ctx.config().probe_episodes),
                                  fmt::format("diagnose: probe episodes {} {}", ctx.runs()[r].label, task));
        nlohmann::json j = ctx.Tag(int(r), task);
        j.update(RunOne(traces));
        return j;
      });
    }
  return out;
}

ReportSection Section(const DiagnoseContext& ctx, const nlohmann::json& j) {
  ReportSection s;
  s.title = "Linear probe of the cue";
  s.paragraphs.push_back(fmt::format(
      "Held-out accuracy of a linear (ridge) read-out of the cue from the memory M_t, per step "
      "relative to the reveal, on {} recorded episodes (fit on the first two thirds, λ by "
      "cross-validation there, scored on the last third). r < 0 before the reveal: the cue was "
      "shown at the start and hidden after cue_steps; the memory written at r = −1 can only hold "
      "the cue if it carried it through the empty phase. Chance: the held-out majority class.",
      ctx.config().probe_episodes));
  LinePlot p;
  p.title = "Cue decoded from the memory: held-out accuracy per step";
  p.x_label = "steps from the reveal";
  p.y_label = "held-out accuracy";
  p.y_min = 0.0;
  p.y_max = 1.0;
  p.markers.push_back({0.0, "reveal", "#444444"});
  ReportTable t;
  t.caption = "Held-out accuracy (chance) at the last empty step r = −1 and at the reveal r = 0.";
  t.header = {"run", "task", "r = −1", "r = 0", "chance", "held-out episodes"};
  int idx = 0;
  for (auto it = j.begin(); it != j.end(); ++it, ++idx) {
    const nlohmann::json& e = it.value();
    if (e.value("memory_tokens", 0) == 0) {
      t.rows.push_back({e["run"], ShortTask(e["task"]), "(m = 0: no memory)", "–", "–", "–"});
      continue;
    }
    LineSeries acc, chance;
    acc.name = Label(ctx, e);
    chance.name = acc.name + " · chance";
    acc.colour = chance.colour = PaletteColour(idx);
    acc.markers = true;
    chance.dashed = true;
    chance.width = 1.0;
    std::string m1 = "–", z0 = "–", ch = "–", ho = "–";
    for (const auto& row : e["steps"]) {
      const int r = row["r"].get<int>();
      acc.x.push_back(r);
      chance.x.push_back(r);
      acc.y.push_back(Number(row, "accuracy"));
      chance.y.push_back(Number(row, "chance"));
      if (r == -1) {
        m1 = Fixed(Number(row, "accuracy"), 2);
        ch = Fixed(Number(row, "chance"), 2);
        ho = row.contains("held_out") ? std::to_string(row["held_out"].get<int>()) : "–";
      }
      if (r == 0) z0 = Fixed(Number(row, "accuracy"), 2);
    }
    p.series.push_back(acc);
    p.series.push_back(chance);
    t.rows.push_back({e["run"], ShortTask(e["task"]), m1, z0, ch, ho});
    s.data_files.push_back("linear_probe/" + it.key() + ".json");
  }
  if (!p.series.empty())
    s.figures.push_back(SvgFigure(RenderLinePlot(p), "Solid: probe accuracy; dashed: chance."));
  s.tables.push_back(t);
  return s;
}

}  // namespace

Diagnostic LinearProbeDiagnostic() {
  return {"linear_probe", "Linear probe of the cue", Run, Section};
}

}  // namespace muvla::diag
