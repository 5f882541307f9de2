// muvla diagnose --checkpoint RUN [--checkpoint RUN ...] --tasks NAME,... --out DIR: how trained
// policies use their memory, with no training (the paper's RQ2/RQ3 diagnostics, diag/diagnose.h):
// memory dynamics, attention rollout, interventions (noise, freeze_first, zero, swap), the chunk
// sweep, the phase-length sweep, the colour swap, a linear probe of the cue, costs and rollout
// videos, in DIR/report.html with every figure's data beside it. Rerunning with the same --out
// resumes (finished conditions are read back); another question in the same DIR is refused.
#include <cstdio>

#include <fmt/format.h>

#include "cli/commands.h"
#include "core/error.h"
#include "core/files.h"
#include "diag/diagnose.h"
#include "eval/benchmark.h"
#include "eval/rollout.h"
#include "eval/splits.h"

namespace muvla::cli {

namespace {

struct DiagnoseArgs {
  diag::DiagnoseConfig config;
  std::vector<std::string> tasks;
  bool validation = false;
  bool no_videos = false;
  int threads = 0;
};

// The command as a user would type it again (every option that differs from its default).
std::string CommandOf(const diag::DiagnoseConfig& c, const std::vector<std::string>& tasks,
                      bool validation, int threads) {
  const diag::DiagnoseConfig d;
  auto join = [](const auto& v) {
    std::string s;
    for (const auto& x : v) s += (s.empty() ? "" : ",") + fmt::format("{}", x);
    return s;
  };
  std::string s = "muvla diagnose";
  for (const std::string& ck : c.checkpoints) s += " --checkpoint " + ck;
  s += " --tasks " + join(tasks) + " --out " + c.out;
  if (c.episodes != d.episodes) s += fmt::format(" --episodes {}", c.episodes);
  if (c.phase_episodes != d.phase_episodes) s += fmt::format(" --phase-episodes {}", c.phase_episodes);
  if (c.probe_episodes != d.probe_episodes) s += fmt::format(" --probe-episodes {}", c.probe_episodes);
  if (c.chunks != d.chunks) s += " --chunks " + join(c.chunks);
  if (c.phase_lengths != d.phase_lengths) s += " --phase-lengths " + join(c.phase_lengths);
  if (c.ood_colours != d.ood_colours) s += " --ood-colours " + join(c.ood_colours);
  if (!c.only.empty()) s += " --only " + join(c.only);
  if (c.num_envs != d.num_envs) s += fmt::format(" --num-envs {}", c.num_envs);
  // the thread counts change no number but the cost section's timings
  if (c.env_threads != d.env_threads) s += fmt::format(" --env-threads {}", c.env_threads);
  if (threads != 0) s += fmt::format(" --threads {}", threads);
  if (validation) s += " --validation";
  if (!c.videos) s += " --no-videos";
  return s;
}

}  // namespace

void AddDiagnoseCommand(CLI::App& app) {
  auto args = std::make_shared<DiagnoseArgs>();
  CLI::App* cmd = app.add_subcommand(
      "diagnose", "How trained policies use their memory: dynamics, attention, interventions, "
                  "sweeps, probes, cost, videos (DIR/report.html)");
  cmd->add_option("--checkpoint", args->config.checkpoints,
                  "Run directory or released run (repeatable: one report compares them)")
      ->required();
  cmd->add_option("--tasks", args->tasks, "Comma list of task ids or splits")->required()
      ->delimiter(',');
  cmd->add_option("--out", args->config.out, "Output directory (resumable)")->required();
  cmd->add_option("--episodes", args->config.episodes, "Episodes per condition")
      ->capture_default_str()->check(AtLeast(2));
  cmd->add_option("--phase-episodes", args->config.phase_episodes,
                  "Episodes per phase length (long episodes)")->capture_default_str()
      ->check(AtLeast(2));
  cmd->add_option("--probe-episodes", args->config.probe_episodes,
                  "Recorded episodes for the linear probe")->capture_default_str()
      ->check(AtLeast(30));
  cmd->add_option("--chunks", args->config.chunks, "Chunk sweep values")->delimiter(',')
      ->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_option("--phase-lengths", args->config.phase_lengths, "Phase-length sweep values")
      ->delimiter(',')->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_option("--ood-colours", args->config.ood_colours, "Colour-swap values (0..5)")
      ->delimiter(',')->capture_default_str()->check(CLI::Range(0, 5));
  cmd->add_option("--only", args->config.only,
                  "Run only these diagnostics (comma list: memory_dynamics, attention, "
                  "interventions, chunk_sweep, phase_sweep, colour_swap, linear_probe, cost, "
                  "videos)")->delimiter(',');
  cmd->add_option("--num-envs", args->config.num_envs, "Environments answered per forward")
      ->capture_default_str()->check(AtLeast(1));
  cmd->add_option("--env-threads", args->config.env_threads,
                  "Threads stepping the environments (0 = half the cores, at most num-envs)")
      ->capture_default_str()->check(AtLeast(0));
  cmd->add_option("--threads", args->threads,
                  "intra-op threads for the forward (0 = the cores the environment threads leave "
                  "free)")
      ->check(AtLeast(0));
  cmd->add_flag("--validation", args->validation,
                "Seed the validation range 3000000000 + i instead of the protocol's");
  cmd->add_flag("--no-videos", args->no_videos, "Skip the rollout videos");
  cmd->callback([args] {
    torch::set_num_threads(eval::RolloutForwardThreads(args->threads, args->config.env_threads,
                                                       args->config.num_envs, true));
    diag::DiagnoseConfig c = args->config;
    c.tasks = eval::ResolveTaskList(args->tasks);
    c.seed_base = args->validation ? eval::kValidationSeedBase : eval::kEvalSeedBase;
    c.videos = !args->no_videos;
    c.command = CommandOf(c, args->tasks, args->validation, args->threads);
    diag::RunDiagnose(c);
    std::printf("%s\nreport: %s/report.html (tables: report.txt, numbers: summary.json)\n",
                core::ReadFile(c.out + "/report.txt").c_str(), c.out.c_str());
  });
}

}  // namespace muvla::cli
