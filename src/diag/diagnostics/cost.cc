// Cost table (the paper's Appendix "cost", Tables cost-eval and cost-train, measured on 8×H100):
// per query, the forward latency (one environment, the policy's whole Act: preprocessing, the
// forward, the memory write), the environment step, the closed-loop rate and the multiply-add
// FLOPs (model::ForwardFlops); per training step, what the run's cost.json recorded (wall time
// per step, peak memory, the whole training time) and the FLOPs estimated as 3 × forward per
// sample (forward + backward). Measured here on this machine's CPU, for scale beside the
// paper's GPU figures.
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cmath>

#include <fmt/format.h>

#include "core/progress.h"
#include "diag/diagnostics/diagnostics.h"
#include "model/inputs.h"

namespace muvla::diag {

namespace {

// Times the wrapped policy's Act calls.
class TimedPolicy final : public eval::Policy {
 public:
  explicit TimedPolicy(eval::Policy* inner) : inner_(inner) {}
  std::string name() const override { return inner_->name(); }
  void Reset(int n) override { inner_->Reset(n); }
  void BeginEpisode(int env) override { inner_->BeginEpisode(env); }
  std::vector<core::Action> Act(const std::vector<eval::PolicyInput>& inputs) override {
    const auto t0 = std::chrono::steady_clock::now();
    auto a = inner_->Act(inputs);
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    return a;
  }
  std::vector<double> ms;

 private:
  eval::Policy* inner_;
};

double Median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

nlohmann::json Measure(DiagnoseContext& ctx, int run, const std::string& task) {
  eval::VlaPolicy* policy = ctx.Policy(run, 1);
  const train::LoadedCheckpoint& ck = policy->checkpoint();
  TimedPolicy timed(policy);
  eval::RolloutConfig rc;
  rc.task = task;
  rc.num_envs = 1;
  rc.env_threads = 1;
  const auto t0 = std::chrono::steady_clock::now();
  const auto records = eval::RunEpisodes(rc, &timed, ctx.Seeds(3));
  const double total_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  int steps = 0;
  for (const auto& r : records) steps += r.length;
  double act_ms = 0;
  for (double m : timed.ms) act_ms += m;
  std::vector<double> warm(timed.ms.begin() + std::min<size_t>(3, timed.ms.size()), timed.ms.end());
  int64_t params = 0;
  for (const auto& p : ck.model->parameters()) params += p.numel();
  const int64_t text = model::EncodeTexts(ck.tokenizer, {ProbeTask(task)->instruction()},
                                          ck.model_config.max_text_tokens).len[0].item<int64_t>();
  struct rusage ru {};
  getrusage(RUSAGE_SELF, &ru);
  nlohmann::json j = {
      {"run", ctx.runs()[size_t(run)].label}, {"task", task},
      {"forward_ms_median", Median(warm)}, {"calls", timed.ms.size()},
      {"env_step_ms", steps ? (total_ms - act_ms) / steps : std::nan("")},
      {"steps_per_second", total_ms > 0 ? 1000.0 * steps / total_ms : std::nan("")},
      {"forward_gflops", model::ForwardFlops(ck.model_config, text) / 1e9},
      {"parameters", params},
      {"memory_state_bytes", int64_t(ck.model_config.memory_tokens) * ck.model_config.width * 4},
      {"process_peak_rss_mib", double(ru.ru_maxrss) / 1024.0},
      {"threads", at::get_num_threads()},
      {"compute", ck.model_config.compute}};
  const nlohmann::json cost = eval::CheckpointTrainingCostJson(ck);
  if (cost.is_object() && cost.value("steps", 0) > 0) {
    const double steps_done = Number(cost["steps"]);
    const double samples = cost.value("samples", 0.0);
    j["train"] = {{"seconds_per_step", cost.value("train_seconds", 0.0) / steps_done},
                  {"train_seconds", cost.value("train_seconds", 0.0)},
                  {"steps", cost["steps"]},
                  {"samples_per_step", samples / steps_done},
                  {"gflops_per_step_estimate",
                   3.0 * model::ForwardFlops(ck.model_config, text) * samples / steps_done / 1e9},
                  {"peak_rss_mib", Number(cost, "peak_rss_mib")},
                  {"threads", cost.value("threads", 0)}};
  }
  return j;
}

nlohmann::json Run(DiagnoseContext& ctx) {
  nlohmann::json out = nlohmann::json::object();
  const std::string& task = ctx.config().tasks.front();
  for (size_t r = 0; r < ctx.runs().size(); ++r) {
    const std::string key = Slug(ctx.runs()[r].label, task);
    out[key] = ctx.Cached("cost/" + key + ".json", [&] { return Measure(ctx, int(r), task); });
  }
  return out;
}

ReportSection Section(const DiagnoseContext& ctx, const nlohmann::json& j) {
  ReportSection s;
  s.title = "Cost";
  s.paragraphs.push_back(
      "Per query: the policy's Act for one environment (median over 3 episodes after 3 warm-up "
      "calls), the environment step (the rest of the episode's wall time, rendering included), "
      "the closed-loop rate, the forward pass's multiply-add FLOPs (linears and attention "
      "products, model::ForwardFlops). Per training step: the run's cost.json (this machine's "
      "CPU) and FLOPs estimated as 3 × forward per sample. The paper's μVLA K = 2 (m = 64, "
      "Llama-2-7B backbone, H100): forward 66.65 ms, simulation step 107.55 ms, 9.30 Hz, "
      "15,434 MiB; training forward 20.71 ms per step, 27.44 GiB, 2 d 18 h on 8 × H100.");
  ReportTable q;
  q.caption = "Evaluation cost (this machine, CPU).";
  q.header = {"run", "parameters", "forward (ms)", "env step (ms)", "rate (steps/s)",
              "GFLOPs / query", "memory state (KiB)", "process peak RSS (MiB)", "threads"};
  ReportTable t;
  t.caption = "Training cost from each run's cost.json (this machine, CPU).";
  t.header = {"run", "s / step", "samples / step", "GFLOPs / step (est.)", "peak RSS (MiB)",
              "training time", "threads"};
  for (auto it = j.begin(); it != j.end(); ++it) {
    const nlohmann::json& e = it.value();
    q.rows.push_back({e["run"], fmt::format("{:.2f} M", Number(e, "parameters") / 1e6),
                      Fixed(Number(e, "forward_ms_median"), 1), Fixed(Number(e, "env_step_ms"), 1),
                      Fixed(Number(e, "steps_per_second"), 1), Fixed(Number(e, "forward_gflops"), 3),
                      Fixed(Number(e, "memory_state_bytes") / 1024.0, 1),
                      Fixed(Number(e, "process_peak_rss_mib"), 0),
                      std::to_string(e.value("threads", 0))});
    if (e.contains("train")) {
      const auto& tr = e["train"];
      t.rows.push_back({e["run"], Fixed(Number(tr, "seconds_per_step"), 3),
                        Fixed(Number(tr, "samples_per_step"), 0),
                        Fixed(Number(tr, "gflops_per_step_estimate"), 1),
                        Fixed(Number(tr, "peak_rss_mib"), 0),
                        core::FormatDuration(Number(tr, "train_seconds")),
                        std::to_string(tr.value("threads", 0))});
    } else {
      t.rows.push_back({e["run"], "–", "–", "–", "–", "(no cost.json)", "–"});
    }
    s.data_files.push_back("cost/" + it.key() + ".json");
  }
  BarChart b;
  b.title = "Forward latency per query (ms)";
  b.y_label = "ms";
  b.groups.clear();
  BarSeries bs;
  bs.name = "forward (ms)";
  double top = 1;
  for (auto it = j.begin(); it != j.end(); ++it) {
    b.groups.push_back(it.value()["run"].get<std::string>());
    bs.values.push_back(Number(it.value(), "forward_ms_median"));
    top = std::max(top, Number(it.value(), "forward_ms_median"));
  }
  b.series.push_back(bs);
  b.y_max = std::ceil(top * 1.2);
  b.value_labels = true;
  b.value_decimals = 1;
  b.legend = false;
  b.height = 280;
  s.figures.push_back(SvgFigure(RenderBarChart(b), "Median Act latency for one environment."));
  s.tables.push_back(q);
  s.tables.push_back(t);
  return s;
}

}  // namespace

Diagnostic CostDiagnostic() { return {"cost", "Cost", Run, Section}; }

}  // namespace muvla::diag
