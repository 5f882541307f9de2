// Rollout videos: one chosen episode (the first the first run solves at baseline; the same seed
// for every run) under each intervention, both cameras side by side with the step, the phase,
// the executed action and the intervention drawn on (diag/video.h), as mp4 under DIR/videos/.
#include <fmt/format.h>

#include "core/files.h"
#include "core/image.h"
#include "diag/diagnostics/diagnostics.h"
#include "diag/video.h"

namespace muvla::diag {

namespace {

constexpr int kFps = 4;
const Intervention kShown[] = {Intervention::kNone, Intervention::kNoise,
                               Intervention::kFreezeFirst, Intervention::kZero, Intervention::kSwap};

nlohmann::json Run(DiagnoseContext& ctx) {
  nlohmann::json out = nlohmann::json::object();
  if (!ctx.config().videos) return out;
  for (const std::string& task : ctx.config().tasks) {
    const nlohmann::json pick = ctx.Cached("videos/" + ShortTask(task) + "_episode.json", [&] {
      const auto& first = ctx.Baseline(0, task);
      size_t ep = 0;
      for (size_t i = 0; i < first.size(); ++i)
        if (first[i].record.success_once) { ep = i; break; }
      return nlohmann::json{{"episode", ep}, {"seed", first[ep].record.seed}};
    });
    const size_t ep = pick["episode"].get<size_t>();
    const uint64_t seed = pick["seed"].get<uint64_t>();
    for (size_t r = 0; r < ctx.runs().size(); ++r) {
      const std::string key = Slug(ctx.runs()[r].label, task);
      nlohmann::json e = ctx.Tag(int(r), task);
      e.update({{"episode", ep}, {"seed", seed}, {"videos", nlohmann::json::array()}});
      for (Intervention iv : kShown) {
        if (ctx.runs()[r].memory_tokens() == 0 && iv != Intervention::kNone) continue;
        const std::string file = fmt::format("videos/{}_{}.mp4", key, InterventionName(iv));
        const std::string meta = fmt::format("videos/{}_{}.json", key, InterventionName(iv));
        const std::string poster = fmt::format("videos/{}_{}.png", key, InterventionName(iv));
        nlohmann::json v = ctx.Cached(meta, [&] {
          DiagOptions o;
          o.intervention = iv;
          if (iv == Intervention::kSwap) {
            o.donor_memory = {SwapDonorMemories(ctx.Baseline(int(r), task)).at(ep)};
          }
          eval::RolloutConfig rc;
          rc.task = task;
          rc.num_envs = 1;
          rc.env_threads = 1;
          core::MakeDirs(ctx.out() + "/videos");
          std::unique_ptr<Mp4Writer> writer;
          o.seeds = {seed};
          DiagPolicy diag(ctx.Policy(int(r), 1), o);
          const std::string note = InterventionName(iv);
          int frames = 0;
          bool poster_written = false;
          const auto records = eval::RunEpisodes(
              rc, &diag, {seed},
              [&](int env, int episode, const core::Observation& obs, const core::Action& a,
                  const sim::StepResult&) {
                diag.RecordStep(env, episode);
                core::Image f = VideoFrame(obs, obs.step, obs.phase, a, note);
                if (obs.phase == "act" && !poster_written) {  // the reveal: the decisive frame
                  core::WritePng(ctx.out() + "/" + poster, f);
                  poster_written = true;
                }
                if (!writer)
                  writer = std::make_unique<Mp4Writer>(ctx.out() + "/" + file, f.width, f.height, kFps);
                writer->Add(f);
                ++frames;
              });
          writer->Close();
          return nlohmann::json{{"file", file}, {"poster", poster_written ? poster : ""},
                                {"intervention", note}, {"frames", frames},
                                {"success", records.at(0).success_once}};
        });
        e["videos"].push_back(v);
      }
      out[key] = e;
    }
  }
  return out;
}

ReportSection Section(const DiagnoseContext& ctx, const nlohmann::json& j) {
  ReportSection s;
  s.title = "Rollout videos";
  s.paragraphs.push_back(
      "One episode per run and intervention (the first the first run solves at baseline; the "
      "same seed throughout): both cameras, the step, the phase, the executed action (signed "
      "bars) and the intervention; the still is the reveal, the first step of phase act. "
      "`muvla render --video` writes the same kind of video for any episode.");
  if (!ctx.config().videos) s.paragraphs.push_back("Videos were not asked for (--no-videos).");
  for (auto it = j.begin(); it != j.end(); ++it)
    for (const auto& v : it.value()["videos"])
      s.figures.push_back(VideoFigure(v["file"].get<std::string>(),
                           fmt::format("{} · {} · seed {} · {}: {}", it.value()["run"].get<std::string>(),
                                       ShortTask(it.value()["task"]), it.value()["seed"].get<uint64_t>(),
                                       v["intervention"].get<std::string>(),
                                       v["success"].get<bool>() ? "success" : "failure"),
                           v.value("poster", "")));
  return s;
}

}  // namespace

Diagnostic VideosDiagnostic() { return {"videos", "Rollout videos", Run, Section}; }

}  // namespace muvla::diag
