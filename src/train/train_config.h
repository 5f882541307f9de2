// TrainConfig: the run knobs of `muvla train` ([train] and [data] tables of a run file).
// Torch-free. Every field has its default here, stated once; --help and the resolved config
// printed at start-up come from it.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace muvla::core { class Config; }

namespace muvla::train {

struct TrainConfig {
  // data
  std::vector<std::string> data;  // episode directories pooled together
  std::string loader = "episodic";  // episodic (μVLA streams) | shuffled (OFT steps, R1)
  int batch = 16;                   // B streams / samples per batch (per rank)
  uint64_t seed = 42;               // rank r uses DeriveSeed(seed, r)
  bool augment = true;              // random 90%-area crop + colour jitter
  bool gripper_normalized = false;  // OFT EEF-delta datasets leave the gripper raw
  // L1 over the action dims that vary in the data (varying) or over all of them (all, OFT's
  // real-robot case where every dim varies). See MaskedActionLoss.
  std::string loss_dims = "varying";
  // l1 (OFT, the paper) | mse. L1 sits at the median of sparse targets: an action dimension that
  // is zero at most steps and ±1 at the few decisive ones (DelayedCue's lateral move) stays at
  // 0 for thousands of steps, where squared error learns it (docs/RESULTS.md).
  std::string loss = "l1";
  // Auxiliary losses (not in the paper; our substitute for a pretrained vision backbone):
  // goal_loss_weight · GoalLoss (the goal head, model.goal_head, predicts the privileged goal
  // position at the steps where it is visible); onset_weight multiplies the action loss of the
  // samples at the expert's first move and the step before it.
  float goal_loss_weight = 0.0f;
  // visible: every step from the reveal on; until_onset: only up to the expert's first move,
  // where the goal cannot be read off the arm's own motion (docs/RESULTS.md, session 6).
  std::string goal_steps = "visible";
  // hindsight_loss_weight · GoalLoss of the goal head against the demonstration's own final
  // tcp place, from the step before the expert's first move on (goal_steps = until_onset: that
  // step and the first move only). Unlike goal_loss_weight it reads no simulator state: the
  // target is where the demonstration ends, the sum of its remaining actions.
  float hindsight_loss_weight = 0.0f;
  float onset_weight = 1.0f;
  // object_loss_weight · ObjectLoss: the object head (model.object_slots) predicts every
  // object's place (info.object<k>_*) from the vision tokens at the steps where it is visible.
  float object_loss_weight = 0.0f;
  // heatmap_loss_weight · HeatmapLoss: keypoint map k (model.keypoints) learns to put its
  // softmax on object k's projected pixel in every image where object k is in view (a Gaussian
  // of heatmap_sigma in the [-1, 1] image frame); needs model.object_slots ≤ model.keypoints
  // and episodes recorded with camera poses (docs/FORMATS.md).
  float heatmap_loss_weight = 0.0f;
  float heatmap_sigma = 0.06f;
  // cue_loss_weight · CueLoss: the cue logits (model.cue_classes, or the goal pointer's)
  // classify the episode's cue (info.target) at every step where it is recorded, the empty
  // phase included: a dense signal that the cue must be read back out of memory.
  float cue_loss_weight = 0.0f;
  // Weight of the action loss itself: 0 trains only the auxiliary heads (a perception stage
  // whose checkpoint a policy run then starts from with --init).
  float action_loss_weight = 1.0f;
  // write rule
  std::string write_rule = "tbptt";  // tbptt | ema
  int tbptt_k = 2;                   // K
  float ema_alpha = 0.1f;            // α
  // optimisation
  int64_t steps = 1000;              // optimizer steps (each consumes K · grad_accum batches)
  int grad_accum = 1;
  float lr = 5e-4f;
  std::string schedule = "cosine";   // cosine (μVLA) | multistep (OFT) | constant
  int64_t warmup_steps = 100;
  float warmup_start = 0.1f;         // warmup from warmup_start·lr to lr
  float lr_min_ratio = 0.1f;
  int64_t decay_step = 0;            // multistep: lr × 0.1 from this step (0 = 80% of steps)
  float weight_decay = 0.01f;
  float beta1 = 0.9f, beta2 = 0.999f, adam_eps = 1e-8f;
  float grad_clip = 0.0f;            // 0 = no clipping (the paper's setting)
  // bookkeeping
  int64_t log_every = 25;
  int64_t checkpoint_every = 0;      // 0 = only at the end
  int threads = 0;                   // intra-op threads (0 = leave libtorch's default)
  std::string out = "runs/default";
  std::string init;                  // checkpoint to fine-tune from (--init)
  // Tensors of the model (a name, or a module prefix such as "head_goal2") that may start at
  // their fresh initialisation when `init` has them with another shape (e.g. the goal head's
  // last layer when model.goal_pointer turns 3 outputs into object_slots logits). Any other
  // shape mismatch is an error naming every such tensor. memory_init is always allowed: the
  // memory count (m) is what a control changes. Tensors that the init lacks start fresh when
  // they belong to a module the condition adds (the auxiliary heads, the keypoint encoder,
  // vision_norm); the fresh ones go to the log and to trainer.json ("init").
  std::vector<std::string> init_fresh;

  int window() const { return write_rule == "ema" ? 1 : tbptt_k; }  // batches per backward
  // The batches (per rank) that `steps` optimizer steps read.
  int64_t BatchesOf(int64_t steps) const { return steps * window() * grad_accum; }
  void Validate() const;
  std::string ToJson() const;
  static TrainConfig FromJson(const std::string& json, const std::string& source);
  static TrainConfig FromConfig(const core::Config& config, const TrainConfig& base);
};

// Learning rate at optimizer step `step` (0-based).
double LearningRate(const TrainConfig& config, int64_t step);

}  // namespace muvla::train
