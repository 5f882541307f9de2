// Interventions on the memory channel under the benchmark protocol (the paper's §"Causal
// intervention", Figure "intervention"): the success rate of the baseline episodes against
//   noise         M_t replaced by Gaussian noise of its own per-token scale before every forward,
//   freeze_first  the state locked to M_1,
//   zero          the memory zeroed before every forward,
//   swap          at the reveal, the memory of another episode whose cue differs (the next
//                 episode in seed order with another target), then evolving normally;
// (diag/recorder.h). For swap, also how often the arm goes to the *donor's* cue: the candidate
// the TCP came closest to in phase act (diag::ChosenCandidate). Paper, RememberColor5, K = 2:
// noise 0.94 → 0.09, freeze_first 0.36. With m = 0 every intervention is the identity, so only
// the baseline is run.
#include <fmt/format.h>

#include "core/files.h"
#include "diag/diagnostics/diagnostics.h"

namespace muvla::diag {

namespace {

const Intervention kAll[] = {Intervention::kNoise, Intervention::kFreezeFirst, Intervention::kZero,
                             Intervention::kSwap};

// Per episode i with targets[i] (-1: none recorded): the donor index (the next episode,
// cyclically, whose target differs), or -1.
std::vector<int> Donors(const std::vector<int>& targets) {
  const int n = int(targets.size());
  std::vector<int> donor(size_t(n), -1);
  for (int i = 0; i < n; ++i) {
    if (targets[size_t(i)] < 0) continue;
    for (int d = 1; d < n; ++d) {
      const int o = targets[size_t((i + d) % n)];
      if (o >= 0 && o != targets[size_t(i)]) {
        donor[size_t(i)] = (i + d) % n;
        break;
      }
    }
  }
  return donor;
}

// The memory an episode read at its swap step (the reveal).
torch::Tensor SwapMemory(const EpisodeTrace& e) {
  const int reveal = RevealStep(e);
  return reveal >= 0 ? e.steps.at(size_t(reveal)).memory_in : torch::Tensor();
}

}  // namespace

// Shared with videos.cc: the donors' memories of `traces` for the swap intervention.
std::vector<torch::Tensor> SwapDonorMemories(const std::vector<EpisodeTrace>& traces) {
  std::vector<int> targets;
  for (const EpisodeTrace& t : traces)
    targets.push_back(t.record.info.count("target") ? int(t.record.info.at("target")) : -1);
  std::vector<torch::Tensor> out;
  for (int d : Donors(targets)) out.push_back(d >= 0 ? SwapMemory(traces[size_t(d)]) : torch::Tensor());
  return out;
}

namespace {

nlohmann::json Run(DiagnoseContext& ctx) {
  nlohmann::json out = nlohmann::json::object();
  const int episodes = ctx.config().episodes;
  for (size_t r = 0; r < ctx.runs().size(); ++r)
    for (const std::string& task : ctx.config().tasks) {
      const std::string key = Slug(ctx.runs()[r].label, task);
      nlohmann::json e = ctx.Tag(int(r), task);
      const nlohmann::json base = ctx.Cached("interventions/" + key + "_none.json", [&] {
        const auto& traces = ctx.Baseline(int(r), task);
        nlohmann::json j = Summarize(traces, ctx.BaselineSeconds(int(r), task)).ToJson();
        j["intervention"] = "none";
        return j;
      });
      e["none"] = base;
      if (ctx.runs()[r].memory_tokens() > 0) {
        for (Intervention iv : kAll) {
          std::vector<torch::Tensor> donors;
          const std::string name = fmt::format("interventions/{}_{}.json", key, InterventionName(iv));
          if (iv == Intervention::kSwap && !core::FileExists(ctx.out() + "/" + name))
            donors = SwapDonorMemories(ctx.Baseline(int(r), task));
          ConditionResult c =
              ctx.Evaluate(name, int(r), task, {}, 1, iv, episodes, donors);
          nlohmann::json cj = c.ToJson();
          if (iv == Intervention::kSwap) {
            // the donor's cue, from the baseline's targets in the same seed order
            const std::vector<int> targets = base["extra"]["target"].get<std::vector<int>>();
            const std::vector<int> d = Donors(targets);
            int follow = 0, own = 0, n = 0;
            for (size_t i = 0; i < d.size(); ++i) {
              const int chosen = c.extra["chosen"][i].get<int>();
              if (d[i] < 0 || chosen < 0) continue;
              ++n;
              follow += chosen == targets[size_t(d[i])] ? 1 : 0;
              own += chosen == targets[i] ? 1 : 0;
            }
            cj["donor_follow"] = n ? double(follow) / n : std::nan("");
            cj["own_cue"] = n ? double(own) / n : std::nan("");
            cj["swap_episodes"] = n;
          }
          e[InterventionName(iv)] = cj;
        }
      }
      // the check of ChosenCandidate against the task's own chosen_correct, on the baseline
      const auto& bx = base["extra"];
      int agree = 0, n = 0;
      if (bx.contains("chosen_correct")) {
        for (size_t i = 0; i < bx["chosen"].size(); ++i) {
          if (bx["chosen"][i].get<int>() < 0) continue;
          ++n;
          agree += (bx["chosen"][i].get<int>() == bx["target"][i].get<int>()) ? 1 : 0;
        }
        e["chosen_by_tcp_correct"] = n ? double(agree) / n : std::nan("");
      }
      out[key] = e;
    }
  return out;
}

ReportSection Section(const DiagnoseContext& ctx, const nlohmann::json& j) {
  ReportSection s;
  s.title = "Interventions on the memory";
  s.paragraphs.push_back(
      "Success rate under the benchmark protocol (the same seeds for every condition) when the "
      "memory is tampered with at inference. noise: M_t replaced before every forward by "
      "Gaussian noise with each token's own mean and spread; freeze_first: the state locked to "
      "M_1; zero: M_t = 0; swap: at the reveal the memory of another episode with a different "
      "cue. If the policy reads its memory, noise and zero collapse the cue-recall tasks, and "
      "under swap the arm follows the donor's cue. Paper (RememberColor5, K = 2): noise 0.94 → "
      "0.09, freeze_first 0.36. Brackets: Wilson 95 % intervals.");
  ReportTable t;
  t.caption = "Success rate per intervention; swap also: the share of episodes whose arm went to "
              "the donor's cue (donor-follow) and to its own cue.";
  t.header = {"run", "task", "baseline", "noise", "freeze_first", "zero", "swap",
              "swap: donor-follow", "swap: own cue"};
  BarChart bars;
  bars.title = "Success rate under each intervention";
  bars.y_label = "success rate";
  bars.groups = {"baseline", "noise", "freeze_first", "zero", "swap"};
  int idx = 0;
  for (auto it = j.begin(); it != j.end(); ++it, ++idx) {
    const nlohmann::json& e = it.value();
    const bool mem = e["memory_tokens"].get<int>() > 0;
    auto cell = [&](const char* k) {
      if (!mem && std::string(k) != "none") return std::string("= baseline (m = 0)");
      return RateWithInterval(ConditionResult::FromJson(e[k]));
    };
    t.rows.push_back({e["run"], ShortTask(e["task"]), cell("none"), cell("noise"),
                      cell("freeze_first"), cell("zero"), cell("swap"),
                      mem ? Fixed(Number(e["swap"], "donor_follow"), 2) : "–",
                      mem ? Fixed(Number(e["swap"], "own_cue"), 2) : "–"});
    BarSeries bs;
    bs.name = Label(ctx, e);
    bs.colour = PaletteColour(idx);
    for (const char* k : {"none", "noise", "freeze_first", "zero", "swap"}) {
      const nlohmann::json& c = mem ? e[k] : e["none"];
      bs.values.push_back(Number(c["success_rate"]));
      bs.lo.push_back(Number(c["ci95"][0]));
      bs.hi.push_back(Number(c["ci95"][1]));
    }
    const bool paper = e["task"].get<std::string>() == "RememberColor5-VLA-v0" && mem &&
                       e["run"].get<std::string>().find("k2") != std::string::npos;
    if (paper) bs.reference = {0.94, 0.09, 0.36, std::nan(""), std::nan("")};
    bars.series.push_back(bs);
    s.data_files.push_back("interventions/" + it.key() + "_none.json");
    if (mem)
      for (const char* k : {"noise", "freeze_first", "zero", "swap"})
        s.data_files.push_back("interventions/" + it.key() + "_" + k + ".json");
    if (e.contains("chosen_by_tcp_correct"))
      s.paragraphs.push_back(fmt::format(
          "{} on {}: the candidate the TCP came closest to (used for donor-follow) is the target "
          "in {} of the baseline episodes; the task's own chosen_correct: {}.",
          e["run"].get<std::string>(), ShortTask(e["task"]),
          Fixed(Number(e["chosen_by_tcp_correct"]), 2),
          Fixed(Number(e["none"]["extra"], "chosen_correct"), 2)));
  }
  bars.value_labels = true;
  bars.width = 760;
  s.figures.push_back(SvgFigure(RenderBarChart(bars),
                       "Bars: our runs (95 % intervals); black dashes: the paper's K = 2 values "
                       "on RememberColor5 (baseline, noise, freeze_first)."));
  s.tables.push_back(t);
  return s;
}

}  // namespace

Diagnostic InterventionsDiagnostic() {
  return {"interventions", "Interventions on the memory", Run, Section};
}

}  // namespace muvla::diag
