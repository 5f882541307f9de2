// muvla render --task NAME --seed S --out FILE.png: a contact sheet of one episode (default:
// the scripted expert), every observation o_0 … o_T with both cameras, the step index and the
// phase drawn on each tile. The same listing (step, phase, action, success) is printed and
// written next to the image as FILE.png.txt. With --checkpoint the episode is a trained VLA's,
// and the listing puts the privileged expert's action for the same state beside each policy
// action (where the policy departs from the demonstrations). --video FILE.mp4 also (or, without
// --out, instead) writes the episode as an mp4 (diag::VideoFrame per step: both cameras, step,
// phase and the executed action's 7 components as signed bars; the final observation last,
// without bars) at --fps frames per second; the listing then goes to FILE.mp4.txt when there is
// no --out.
#include <cstdio>
#include <limits>
#include <memory>

#include "cli/commands.h"
#include "core/error.h"
#include "core/files.h"
#include "core/image.h"
#include "diag/video.h"
#include "eval/contact_sheet.h"
#include "eval/policies.h"
#include "eval/rollout.h"
#include "eval/vla_policy.h"
#include "sim/task.h"
#include "sim/task_util.h"
#include "train/checkpoint.h"

namespace muvla::cli {

namespace {

struct RenderArgs {
  std::string task;
  uint64_t seed = 0;
  std::string out;
  std::string video;
  int fps = 5;
  std::string policy = "expert";
  int columns = 6;
  int downscale = 1;
  std::vector<std::string> params;
  std::string checkpoint;
  int chunk = 1;
  bool expert_acts = false;
};

// Acts with `inner` and records what the scripted expert would do in the same state; with
// `expert_acts` the roles swap: the expert acts (the demonstrations' states) and the inner
// policy's answer is what gets recorded.
class ExpertShadow final : public eval::Policy {
 public:
  ExpertShadow(std::unique_ptr<eval::Policy> inner, bool expert_acts)
      : inner_(std::move(inner)), expert_acts_(expert_acts) {}
  std::string name() const override { return inner_->name(); }
  void Reset(int num_envs) override { inner_->Reset(num_envs); }
  void BeginEpisode(int env) override { inner_->BeginEpisode(env); }
  std::vector<core::Action> Act(const std::vector<eval::PolicyInput>& inputs) override {
    MUVLA_CHECK(inputs.size() == 1 && inputs[0].task != nullptr,
                "render: one environment with task access expected");
    core::Action expert = inputs[0].task->ExpertAction();
    std::vector<core::Action> own = inner_->Act(inputs);
    if (!expert_acts_) {
      shadow_action_ = expert;
      return own;
    }
    shadow_action_ = own[0];
    return {expert};
  }
  // the action that was not executed
  const core::Action& shadow_action() const { return shadow_action_; }

 private:
  std::unique_ptr<eval::Policy> inner_;
  bool expert_acts_;
  core::Action shadow_action_;
};

void RunRender(const RenderArgs& args) {
  MUVLA_CHECK(!args.out.empty() || !args.video.empty(),
              "render: nothing to write: give --out FILE.png (contact sheet), --video FILE.mp4, "
              "or both");
  std::unique_ptr<eval::Policy> policy;
  ExpertShadow* shadow = nullptr;
  std::string policy_name = args.policy;
  if (!args.checkpoint.empty()) {
    auto ck = std::make_shared<train::LoadedCheckpoint>(train::LoadCheckpoint(args.checkpoint));
    eval::VlaPolicyOptions options;
    options.chunk_exec = args.chunk;
    auto s = std::make_unique<ExpertShadow>(std::make_unique<eval::VlaPolicy>(ck, options),
                                            args.expert_acts);
    shadow = s.get();
    policy_name = s->name();
    policy = std::move(s);
  } else {
    MUVLA_CHECK(args.chunk == 1 && !args.expert_acts, "--chunk and --expert-acts need --checkpoint");
    policy = eval::MakeReferencePolicy(args.policy, args.seed);
  }
  eval::RolloutConfig rc{sim::FindTask(args.task).name, sim::ParseTaskParams(args.params), 1};
  std::vector<core::Observation> frames;
  std::vector<core::Action> actions;  // executed at frames[i]
  std::string listing = fmt::format("# {} seed {} policy {}\n# step phase success reward action[7]{}\n",
                                    rc.task, args.seed,
                                    args.expert_acts ? "expert (VLA " + policy_name + " shadowed)"
                                                     : policy_name,
                                    !shadow ? ""
                                    : args.expert_acts
                                        ? " | VLA action[7] in the same state (not executed)"
                                        : " | expert action[7] in the same state");
  core::Observation last;
  eval::RunEpisodes(rc, policy.get(), {args.seed},
                    [&](int, int, const core::Observation& obs, const core::Action& a,
                        const sim::StepResult& r) {
                      frames.push_back(obs);
                      actions.push_back(a);
                      listing += fmt::format("{:3d} {:6s} {:d} {:.3f} {:+.3f}", obs.step,
                                             obs.phase, int(r.success), r.reward,
                                             fmt::join(a, " "));
                      if (shadow)
                        listing += fmt::format(" | {:+.3f}", fmt::join(shadow->shadow_action(), " "));
                      listing += "\n";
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
  if (!args.out.empty()) {
    eval::ContactSheetOptions options;
    options.columns = args.columns;
    options.downscale = args.downscale;
    core::WritePng(args.out, eval::BuildContactSheet(frames, options));
  }
  std::string codec;
  if (!args.video.empty()) {
    core::Action no_action;  // the final observation: nothing executed, no bars
    no_action.fill(std::numeric_limits<float>::quiet_NaN());
    std::unique_ptr<diag::Mp4Writer> writer;
    for (size_t i = 0; i < frames.size(); ++i) {
      const bool is_final = i == actions.size();
      const core::Image image = diag::VideoFrame(frames[i], frames[i].step, frames[i].phase,
                                                 is_final ? no_action : actions[i],
                                                 is_final ? "final" : "");
      if (!writer)
        writer = std::make_unique<diag::Mp4Writer>(args.video, image.width, image.height,
                                                   args.fps);
      writer->Add(image);
    }
    writer->Close();
    codec = writer->codec();
  }
  const std::string listing_path = (args.out.empty() ? args.video : args.out) + ".txt";
  core::WriteFileAtomic(listing_path, listing);
  std::printf("%s", listing.c_str());
  if (!args.out.empty())
    std::printf("wrote %s (%zu frames) and %s\n", args.out.c_str(), frames.size(),
                listing_path.c_str());
  if (!args.video.empty())
    std::printf("wrote %s (%zu frames at %d fps, %s)%s%s\n", args.video.c_str(), frames.size(),
                args.fps, codec.c_str(), args.out.empty() ? " and " : "",
                args.out.empty() ? listing_path.c_str() : "");
}

}  // namespace

void AddRenderCommand(CLI::App& app) {
  auto args = std::make_shared<RenderArgs>();
  CLI::App* cmd = app.add_subcommand("render",
                                     "Contact sheet and/or video of one episode (what the policy "
                                     "sees)");
  cmd->add_option("--task", args->task, "Task id (see `muvla tasks`)")->required();
  cmd->add_option("--seed", args->seed, "Episode seed")->capture_default_str()
      ->check(AtLeast(0));
  cmd->add_option("--out", args->out, "Output PNG (contact sheet); --out or --video is required");
  cmd->add_option("--video", args->video,
                  "Also (or, without --out, instead) write the episode as an mp4 (H.264)");
  cmd->add_option("--fps", args->fps, "Frames per second of --video")->capture_default_str()
      ->check(AtLeast(1));
  cmd->add_option("--policy", args->policy, "expert | random | zero")->capture_default_str();
  cmd->add_option("--columns", args->columns, "Tiles per row")->capture_default_str()
      ->check(AtLeast(1));
  cmd->add_option("--downscale", args->downscale, "Shrink camera images by this factor")
      ->capture_default_str()
      ->check(AtLeast(1));
  cmd->add_option("--param", args->params, "Task parameter override key=value (repeatable)");
  cmd->add_option("--checkpoint", args->checkpoint,
                  "A trained VLA acts (checkpoint dir or run dir); the expert's action is listed "
                  "beside each of its actions");
  cmd->add_flag("--expert-acts", args->expert_acts,
               "With --checkpoint: the expert acts and the VLA's action is listed beside it "
               "(the policy on the demonstrations' states)");
  cmd->add_option("--chunk", args->chunk, "VLA: actions executed per query (1 = receding horizon)")
      ->capture_default_str()
      ->check(AtLeast(1));
  cmd->callback([args] { RunRender(*args); });
}

}  // namespace muvla::cli
