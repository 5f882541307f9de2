// Phase-length sweep (the paper's RememberColor5-PhaseN probe): the cue and the empty phase
// both fixed to N ∈ {3, 5, 10, 20, 50, 100} steps (task parameters cue_steps, empty_steps; the
// horizon extends to fit), on the cue-recall tasks. Training drew each phase from 1 … 5, so
// N > 5 asks whether the memory holds past the lengths it was trained on. The paper, K = 2:
// 0.93 at N = 3, about a quarter of that by N = 20.
#include <fmt/format.h>

#include "core/error.h"
#include "diag/diagnostics/diagnostics.h"
#include "sim/task.h"

namespace muvla::diag {

namespace {

std::optional<sim::TaskParams> Params(const std::string& task, int n) {
  sim::TaskParams p = {{"cue_steps", n}, {"empty_steps", n}};
  try {
    ProbeTask(task, p);
  } catch (const core::Error&) {
    return std::nullopt;  // not a task with cue and empty phases
  }
  return p;
}

nlohmann::json Run(DiagnoseContext& ctx) {
  ParamSweep sw;
  sw.dir = "phase_sweep";
  sw.parameter = "N";
  sw.values = ctx.config().phase_lengths;
  sw.episodes = ctx.config().phase_episodes;
  sw.params = Params;
  return RunParamSweep(ctx, sw);
}

ReportSection Section(const DiagnoseContext& ctx, const nlohmann::json& j) {
  ReportSection s;
  s.title = "Phase-length sweep";
  s.paragraphs.push_back(fmt::format(
      "The cue phase and the empty phase both fixed to N steps ({} episodes per N; training drew "
      "each from 1 to 5 steps). The paper (RememberColor5): K = 2 0.93 at N = 3, losing about "
      "75 % of its recall by N = 20; K = 8 flat at 0.31–0.38; EMA below 0.15 from N = 20.",
      ctx.config().phase_episodes));
  if (j.empty()) s.paragraphs.push_back("No task given has cue and empty phases.");
  ParamSweepSection(ctx, j, "N", {}, &s);
  return s;
}

}  // namespace

Diagnostic PhaseSweepDiagnostic() { return {"phase_sweep", "Phase-length sweep", Run, Section}; }

}  // namespace muvla::diag
