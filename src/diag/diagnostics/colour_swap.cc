// Colour swap (the paper's memory-semantic shift probe): k ∈ {0, …, 5} of RememberColor's
// candidate colours replaced by the out-of-distribution palette {Pink, Orange, Purple, Brown,
// White} (task parameter ood_colours), at evaluation only. The paper, RememberColor5: K = 2 the
// most robust, 0.48 at five swaps, no carrier at chance.
#include <fmt/format.h>

#include "diag/diagnostics/diagnostics.h"
#include "sim/task.h"

namespace muvla::diag {

namespace {

std::optional<sim::TaskParams> Params(const std::string& task, int k) {
  if (sim::FindTask(task).family != "RememberColor") return std::nullopt;
  return sim::TaskParams{{"ood_colours", k}};
}

nlohmann::json Run(DiagnoseContext& ctx) {
  ParamSweep sw;
  sw.dir = "colour_swap";
  sw.parameter = "ood";
  sw.values = ctx.config().ood_colours;
  sw.episodes = ctx.config().episodes;
  sw.params = Params;
  return RunParamSweep(ctx, sw);
}

ReportSection Section(const DiagnoseContext& ctx, const nlohmann::json& j) {
  ReportSection s;
  s.title = "Colour swap";
  s.paragraphs.push_back(fmt::format(
      "k of the candidate colours replaced by unseen ones (Pink, Orange, Purple, Brown, White) "
      "at evaluation; {} episodes per k, the protocol seeds (so the layouts and targets are "
      "those of k = 0). The paper (RememberColor5): K = 2 the most robust, 0.48 at k = 5, no "
      "carrier falls to chance.", ctx.config().episodes));
  if (j.empty()) s.paragraphs.push_back("No RememberColor task given.");
  std::vector<double> chance;
  for (auto it = j.begin(); it != j.end(); ++it) {
    const int n = ProbeTask(it.value()["task"].get<std::string>())
                      ->spec().params.at("num_candidates");
    chance.assign(it.value()["values"].size(), 1.0 / n);
    break;
  }
  ParamSweepSection(ctx, j, "ood colours", chance, &s);
  return s;
}

}  // namespace

Diagnostic ColourSwapDiagnostic() { return {"colour_swap", "Colour swap", Run, Section}; }

}  // namespace muvla::diag
