// muvla render --task NAME --seed S --out FILE.png: a contact sheet of one episode (default:
// the scripted expert), every observation o_0 … o_T with both cameras, the step index and the
// phase drawn on each tile. The same listing (step, phase, action, success) is printed and
// written next to the image as FILE.png.txt.
#include <cstdio>

#include "cli/commands.h"
#include "core/error.h"
#include "core/files.h"
#include "core/image.h"
#include "eval/contact_sheet.h"
#include "eval/policies.h"
#include "eval/rollout.h"
#include "sim/task_util.h"

namespace muvla::cli {

namespace {

struct RenderArgs {
  std::string task;
  uint64_t seed = 0;
  std::string out;
  std::string policy = "expert";
  int columns = 6;
  int downscale = 1;
  std::vector<std::string> params;
};

void RunRender(const RenderArgs& args) {
  auto policy = eval::MakeReferencePolicy(args.policy, args.seed);
  eval::RolloutConfig rc{sim::FindTask(args.task).name, sim::ParseTaskParams(args.params), 1};
  std::vector<core::Observation> frames;
  std::string listing = fmt::format("# {} seed {} policy {}\n# step phase success action[7]\n",
                                    rc.task, args.seed, args.policy);
  core::Observation last;
  eval::RunEpisodes(rc, policy.get(), {args.seed},
                    [&](int, const core::Observation& obs, const core::Action& a,
                        const sim::StepResult& r) {
                      frames.push_back(obs);
                      listing += fmt::format("{:3d} {:6s} {:d} {:+.3f}\n", obs.step, obs.phase,
                                             int(r.success), fmt::join(a, " "));
                      last = r.observation;
                    },
                    [&](const eval::EpisodeRecord& r) {
                      listing += fmt::format("{:3d} {:6s} (final observation)\n# success_once "
                                             "{} first_success {} length {}\n", last.step,
                                             last.phase, int(r.success_once), r.first_success,
                                             r.length);
                      for (const auto& [k, v] : r.info) listing += fmt::format("# {} {}\n", k, v);
                    });
  frames.push_back(last);
  eval::ContactSheetOptions options;
  options.columns = args.columns;
  options.downscale = args.downscale;
  core::WritePng(args.out, eval::BuildContactSheet(frames, options));
  core::WriteFileAtomic(args.out + ".txt", listing);
  std::printf("%s", listing.c_str());
  std::printf("wrote %s (%zu frames) and %s.txt\n", args.out.c_str(), frames.size(),
              args.out.c_str());
}

}  // namespace

void AddRenderCommand(CLI::App& app) {
  auto args = std::make_shared<RenderArgs>();
  CLI::App* cmd = app.add_subcommand("render", "Contact sheet of one episode (what the policy sees)");
  cmd->add_option("--task", args->task, "Task id (see `muvla tasks`)")->required();
  cmd->add_option("--seed", args->seed, "Episode seed")->capture_default_str();
  cmd->add_option("--out", args->out, "Output PNG")->required();
  cmd->add_option("--policy", args->policy, "expert | random | zero")->capture_default_str();
  cmd->add_option("--columns", args->columns, "Tiles per row")->capture_default_str();
  cmd->add_option("--downscale", args->downscale, "Shrink camera images by this factor")
      ->capture_default_str();
  cmd->add_option("--param", args->params, "Task parameter override key=value (repeatable)");
  cmd->callback([args] { RunRender(*args); });
}

}  // namespace muvla::cli
