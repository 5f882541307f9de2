// The diagnostics, in the report's order: one line each.
#include "diag/diagnostics/diagnostics.h"

#include <cmath>

#include <fmt/format.h>

#include "core/error.h"

namespace muvla::diag {

const std::vector<Diagnostic>& Diagnostics() {
  static const std::vector<Diagnostic> kAll = {
      MemoryDynamicsDiagnostic(),
      AttentionDiagnostic(),
      InterventionsDiagnostic(),
      ChunkSweepDiagnostic(),
      PhaseSweepDiagnostic(),
      ColourSwapDiagnostic(),
      LinearProbeDiagnostic(),
      CostDiagnostic(),
      VideosDiagnostic(),
  };
  return kAll;
}

std::string ShortTask(const std::string& task) {
  const std::string suffix = "-VLA-v0";
  if (task.size() > suffix.size() && task.compare(task.size() - suffix.size(), suffix.size(), suffix) == 0)
    return task.substr(0, task.size() - suffix.size());
  return task;
}

std::string Slug(const std::string& run, const std::string& task) {
  std::string s = run + "_" + ShortTask(task);
  for (char& c : s)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.')) c = '_';
  return s;
}

std::vector<int> PhaseChanges(const EpisodeTrace& trace, std::vector<std::string>* names) {
  std::vector<int> out;
  for (size_t t = 1; t < trace.steps.size(); ++t) {
    if (trace.steps[t].phase == trace.steps[t - 1].phase) continue;
    out.push_back(int(t));
    if (names) names->push_back(trace.steps[t - 1].phase + "→" + trace.steps[t].phase);
  }
  return out;
}

int RevealStep(const EpisodeTrace& trace) {
  for (const StepTrace& s : trace.steps)
    if (s.phase == "act" && s.t > 0) return s.t;
  return -1;
}

std::vector<XBand> PhaseBands(const EpisodeTrace& trace) {
  std::vector<XBand> bands;
  size_t start = 0;
  for (size_t t = 1; t <= trace.steps.size(); ++t) {
    if (t < trace.steps.size() && trace.steps[t].phase == trace.steps[start].phase) continue;
    const std::string& p = trace.steps[start].phase;
    XBand b;
    b.x0 = double(start) - 0.5;
    b.x1 = double(t) - 0.5;
    b.label = p;
    b.colour = p == "cue" ? "#fbeeb0" : p == "empty" ? "#e6e6e6" : p == "act" ? "#dff2df" : "#dde8f6";
    bands.push_back(b);
    start = t;
  }
  return bands;
}

std::string Label(const DiagnoseContext& ctx, const nlohmann::json& e) {
  const std::string run = e.at("run").get<std::string>();
  return ctx.config().tasks.size() == 1 ? run : run + " · " + ShortTask(e.at("task").get<std::string>());
}

std::unique_ptr<sim::Task> ProbeTask(const std::string& task, sim::TaskParams params) {
  sim::TaskParams quiet = params;
  quiet["render"] = 0;
  try {
    return sim::MakeTask(task, quiet);
  } catch (const core::Error&) {
    return sim::MakeTask(task, params);  // a task without the render parameter
  }
}

double Number(const nlohmann::json& v) { return v.is_number() ? v.get<double>() : std::nan(""); }

double Number(const nlohmann::json& j, const char* key) {
  return j.is_object() && j.contains(key) ? Number(j[key]) : std::nan("");
}

std::string RunColour(int run) { return PaletteColour(run); }

std::string RateWithInterval(const ConditionResult& r) {
  return fmt::format("{:.2f} [{:.2f}, {:.2f}]", r.success_rate, r.ci_low, r.ci_high);
}

std::string Csv(const std::vector<std::string>& header,
                const std::vector<std::vector<std::string>>& rows) {
  auto line = [](const std::vector<std::string>& cells) {
    std::string s;
    for (size_t i = 0; i < cells.size(); ++i) {
      const std::string& c = cells[i];
      const bool quote = c.find_first_of(",\"\n") != std::string::npos;
      std::string q = c;
      if (quote) {
        q = "\"";
        for (char ch : c) q += ch == '"' ? std::string("\"\"") : std::string(1, ch);
        q += "\"";
      }
      s += (i ? "," : "") + q;
    }
    return s + "\n";
  };
  std::string out = line(header);
  for (const auto& r : rows) out += line(r);
  return out;
}

}  // namespace muvla::diag
