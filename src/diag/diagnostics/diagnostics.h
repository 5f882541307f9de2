// The diagnostics of `muvla diagnose`, one file each, listed in registry.cc (the order of the
// report). Each returns its Diagnostic (diag/diagnose.h).
#pragma once

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "diag/diagnose.h"
#include "diag/svg.h"
#include "sim/task.h"

namespace muvla::diag {

Diagnostic MemoryDynamicsDiagnostic();   // memory_dynamics.cc
Diagnostic AttentionDiagnostic();        // attention.cc
Diagnostic InterventionsDiagnostic();    // interventions.cc
Diagnostic ChunkSweepDiagnostic();       // chunk_sweep.cc
Diagnostic PhaseSweepDiagnostic();       // phase_sweep.cc
Diagnostic ColourSwapDiagnostic();       // colour_swap.cc
Diagnostic LinearProbeDiagnostic();      // linear_probe.cc
Diagnostic CostDiagnostic();             // cost.cc
Diagnostic VideosDiagnostic();           // videos.cc

// Shared by the diagnostics' files.
// The reveal of cue-recall episodes: the first step (t > 0) of phase "act", or -1.
int RevealStep(const EpisodeTrace& trace);

// interventions.cc: per episode of `traces` the memory it receives under swap (the donor's
// memory at the donor's reveal; undefined without a donor).
std::vector<torch::Tensor> SwapDonorMemories(const std::vector<EpisodeTrace>& traces);

// sweep.cc: a task-parameter sweep (phase length, colour swap): for each value, every run on
// every task that `params` accepts (nullopt: the task has no such parameter), `episodes`
// episodes, no intervention. JSON per "<run>_<task>": {"run", "task", "values", "results"}.
struct ParamSweep {
  std::string dir;        // the diagnostic's directory
  std::string parameter;  // the swept value's name (for the tables)
  std::vector<int> values;
  int episodes = 100;
  std::function<std::optional<sim::TaskParams>(const std::string& task, int value)> params;
};
nlohmann::json RunParamSweep(DiagnoseContext& ctx, const ParamSweep& sweep);
// The sweep's figure (success against the value, one line per run) and table; `reference`
// adds the paper's values as a dashed line (NaN = none) for runs whose name contains "k2".
void ParamSweepSection(const DiagnoseContext& ctx, const nlohmann::json& j, const std::string& x_label,
                       const std::vector<double>& chance, ReportSection* s);
// A file-name-safe "<run>_<task>" (the task without "-VLA-v0").
std::string Slug(const std::string& run, const std::string& task);
std::string ShortTask(const std::string& task);
// The steps at which an episode's phase changes (t with phase_t != phase_{t-1}), and the names
// "cue→empty" of those changes.
std::vector<int> PhaseChanges(const EpisodeTrace& trace, std::vector<std::string>* names = nullptr);
// Shaded bands of an episode's phases (x in steps), for line plots.
std::vector<XBand> PhaseBands(const EpisodeTrace& trace);
// A figure's name for the entry {"run", "task"}: the run, and the task when several are diagnosed.
std::string Label(const DiagnoseContext& ctx, const nlohmann::json& entry);
// The task with `params`, without rendering where the task allows it (a probe of its spec).
std::unique_ptr<sim::Task> ProbeTask(const std::string& task, sim::TaskParams params = {});
// A JSON number, NaN for null (how the files write NaN) or a missing key.
double Number(const nlohmann::json& v);
double Number(const nlohmann::json& j, const char* key);
// The run's colour in every figure.
std::string RunColour(int run);
// "0.94 [0.88, 0.97]"
std::string RateWithInterval(const ConditionResult& r);
// CSV text of a header and rows.
std::string Csv(const std::vector<std::string>& header,
                const std::vector<std::vector<std::string>>& rows);

}  // namespace muvla::diag
