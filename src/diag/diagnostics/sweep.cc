// Task-parameter sweeps shared by phase_sweep.cc and colour_swap.cc.
#include <cmath>

#include <fmt/format.h>

#include "core/error.h"
#include "diag/diagnostics/diagnostics.h"
#include "sim/task.h"

namespace muvla::diag {

nlohmann::json RunParamSweep(DiagnoseContext& ctx, const ParamSweep& sweep) {
  nlohmann::json out = nlohmann::json::object();
  for (size_t r = 0; r < ctx.runs().size(); ++r)
    for (const std::string& task : ctx.config().tasks) {
      nlohmann::json e = ctx.Tag(int(r), task);
      e.update({{"values", nlohmann::json::array()}, {"results", nlohmann::json::array()}});
      bool any = false;
      for (int v : sweep.values) {
        const std::optional<sim::TaskParams> params = sweep.params(task, v);
        if (!params) continue;
        any = true;
        const std::string name = fmt::format("{}/{}_{}{}.json", sweep.dir,
                                             Slug(ctx.runs()[r].label, task), sweep.parameter, v);
        e["values"].push_back(v);
        e["results"].push_back(ctx.Evaluate(name, int(r), task, *params, 1, Intervention::kNone,
                                            sweep.episodes).ToJson());
        e["results"].back()["file"] = name;
      }
      if (any) out[Slug(ctx.runs()[r].label, task)] = e;
    }
  return out;
}

void ParamSweepSection(const DiagnoseContext& ctx, const nlohmann::json& j, const std::string& x_label,
                       const std::vector<double>& chance, ReportSection* s) {
  LinePlot p;
  p.title = "Success rate against " + x_label;
  p.x_label = x_label;
  p.y_label = "success rate";
  p.y_min = 0.0;
  p.y_max = 1.0;
  ReportTable t;
  t.caption = "Success rate (95 % interval) per value.";
  t.header = {"run", "task"};
  bool header_done = false;
  int idx = 0;
  for (auto it = j.begin(); it != j.end(); ++it, ++idx) {
    const nlohmann::json& e = it.value();
    LineSeries ls;
    ls.name = Label(ctx, e);
    ls.colour = PaletteColour(idx);
    ls.markers = true;
    std::vector<std::string> row{e["run"], ShortTask(e["task"])};
    for (size_t i = 0; i < e["values"].size(); ++i) {
      const ConditionResult c = ConditionResult::FromJson(e["results"][i]);
      ls.x.push_back(Number(e["values"][i]));
      ls.y.push_back(c.success_rate);
      row.push_back(RateWithInterval(c));
      if (!header_done) t.header.push_back(x_label + " = " + std::to_string(e["values"][i].get<int>()));
      s->data_files.push_back(e["results"][i]["file"].get<std::string>());
    }
    header_done = true;
    p.series.push_back(ls);
    t.rows.push_back(row);
  }
  if (!chance.empty() && !p.series.empty()) {
    LineSeries c;
    c.name = "chance (1 / candidates)";
    c.x = p.series.front().x;
    c.y = chance;
    c.y.resize(c.x.size(), chance.back());
    c.colour = "#999999";
    c.dashed = true;
    p.series.push_back(c);
  }
  if (p.series.empty()) return;  // nothing applied: the section says why
  s->figures.push_back(SvgFigure(RenderLinePlot(p), ""));
  s->tables.push_back(t);
}

}  // namespace muvla::diag
