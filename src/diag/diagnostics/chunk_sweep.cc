// Chunk sweep (the paper's §"Robustness to chunked inference"): the open-loop chunk executed per
// query, {1, 2, 4, 8}, with the memory active against zeroed memory (the memory then advances
// once per query). The paper: the gap is largest at chunk 1 (receding horizon), and cue recall
// collapses at chunk >= 2 for every carrier.
#include <fmt/format.h>

#include "diag/diagnostics/diagnostics.h"

namespace muvla::diag {

namespace {

nlohmann::json Run(DiagnoseContext& ctx) {
  nlohmann::json out = nlohmann::json::object();
  for (size_t r = 0; r < ctx.runs().size(); ++r)
    for (const std::string& task : ctx.config().tasks) {
      const std::string key = Slug(ctx.runs()[r].label, task);
      const bool mem = ctx.runs()[r].memory_tokens() > 0;
      const int H = ctx.runs()[r].policy->checkpoint().model_config.chunk;
      nlohmann::json e = ctx.Tag(int(r), task);
      e.update({{"chunks", nlohmann::json::array()}, {"memory", nlohmann::json::array()},
                {"zeroed", nlohmann::json::array()}});
      for (int chunk : ctx.config().chunks) {
        if (chunk > H) continue;  // the model predicts H actions
        e["chunks"].push_back(chunk);
        const std::string name = fmt::format("chunk_sweep/{}_chunk{}", key, chunk);
        ConditionResult a = chunk == 1
            ? ConditionResult::FromJson(ctx.Cached(name + "_memory.json", [&] {
                return Summarize(ctx.Baseline(int(r), task), ctx.BaselineSeconds(int(r), task)).ToJson();
              }))
            : ctx.Evaluate(name + "_memory.json", int(r), task, {}, chunk, Intervention::kNone,
                           ctx.config().episodes);
        e["memory"].push_back(a.ToJson());
        if (mem)
          e["zeroed"].push_back(ctx.Evaluate(name + "_zeroed.json", int(r), task, {}, chunk,
                                             Intervention::kZero, ctx.config().episodes).ToJson());
      }
      out[key] = e;
    }
  return out;
}

ReportSection Section(const DiagnoseContext& ctx, const nlohmann::json& j) {
  ReportSection s;
  s.title = "Chunk sweep";
  s.paragraphs.push_back(
      "Actions executed open-loop per query (1 = receding horizon, the training cadence). With "
      "chunk c the memory advances once per query, a regime the model never trained in. "
      "Memory active (solid) against zeroed before every forward (dashed). The paper: the "
      "with-memory advantage is largest at chunk 1 (RememberColor5, K = 2: 0.94 vs 0.00) and "
      "cue recall collapses at chunk ≥ 2.");
  LinePlot p;
  p.title = "Success rate against the open-loop chunk";
  p.x_label = "actions executed per query";
  p.y_label = "success rate";
  p.y_min = 0.0;
  p.y_max = 1.0;
  ReportTable t;
  t.caption = "Success rate (95 % interval) per chunk; gap = memory − zeroed.";
  t.header = {"run", "task", "chunk", "memory", "zeroed", "gap"};
  int idx = 0;
  for (auto it = j.begin(); it != j.end(); ++it, ++idx) {
    const nlohmann::json& e = it.value();
    const bool mem = e["memory_tokens"].get<int>() > 0;
    LineSeries a, z;
    a.name = Label(ctx, e) + " · memory";
    z.name = Label(ctx, e) + " · zeroed";
    a.colour = z.colour = PaletteColour(idx);
    a.markers = z.markers = true;
    z.dashed = true;
    for (size_t i = 0; i < e["chunks"].size(); ++i) {
      const int c = e["chunks"][i].get<int>();
      const ConditionResult ra = ConditionResult::FromJson(e["memory"][i]);
      a.x.push_back(c);
      a.y.push_back(ra.success_rate);
      std::string zs = "= memory (m = 0)", gap = "–";
      if (mem) {
        const ConditionResult rz = ConditionResult::FromJson(e["zeroed"][i]);
        z.x.push_back(c);
        z.y.push_back(rz.success_rate);
        zs = RateWithInterval(rz);
        gap = Fixed(ra.success_rate - rz.success_rate, 2);
      }
      t.rows.push_back({e["run"], ShortTask(e["task"]), std::to_string(c), RateWithInterval(ra), zs, gap});
      s.data_files.push_back(fmt::format("chunk_sweep/{}_chunk{}_memory.json", it.key(), c));
      if (mem) s.data_files.push_back(fmt::format("chunk_sweep/{}_chunk{}_zeroed.json", it.key(), c));
    }
    p.series.push_back(a);
    if (mem) p.series.push_back(z);
  }
  s.figures.push_back(SvgFigure(RenderLinePlot(p), "Solid: memory active; dashed: zeroed."));
  s.tables.push_back(t);
  return s;
}

}  // namespace

Diagnostic ChunkSweepDiagnostic() { return {"chunk_sweep", "Chunk sweep", Run, Section}; }

}  // namespace muvla::diag
