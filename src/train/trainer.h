// Trainer: the TBPTT / EMA training loop of the paper (Algorithms "TBPTT training loop" and
// "EMA training loop") over a Loader, with AdamW, warmup + cosine schedule, optional gradient
// clipping and accumulation, checkpoints and exact resume.
//
// One optimizer step = grad_accum windows; one window = K batches (EMA: 1). Per batch:
//   M ← ApplyReset(M, is_first, M_init)      (M_init kept in the graph)
//   â, M' ← Vla(o, ℓ, M);  L_acc += L1(â, a; mask) / (K · grad_accum)
//   M ← rule.Next(M', M)
// After each window: L_acc.backward(); M ← M.detach().
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <torch/torch.h>

#include "data/dataset.h"
#include "model/tokenizer.h"
#include "model/vla.h"
#include "train/distributed.h"
#include "train/train_config.h"
#include "train/write_rule.h"

namespace muvla::train {

struct StepMetrics {
  int64_t step = 0;          // optimizer steps done
  double loss = 0;           // mean masked L1 over the step's batches
  double loss_step0 = 0;     // L1 of chunk step 0 only (the executed action)
  double loss_goal = 0;      // mean goal-head L1 (dm) over the visible-goal samples (0 if off)
  double loss_objects = 0;   // mean object-head L1 (dm) over the visible objects (0 if off)
  double loss_heatmap = 0;   // mean HeatmapLoss (nats) over the in-view objects (0 if off)
  double loss_cue = 0;       // mean CueLoss (nats) over the samples with a cue (0 if off)
  double cue_accuracy = 0;   // fraction of those whose top cue logit is the cue (0 if off)
  // the same over the samples whose phase is not "cue": the cue is off screen, so a right
  // answer comes from memory (the cue phase's own samples can read it from the images)
  double cue_accuracy_unseen = 0;
  std::map<std::string, double> loss_by_phase;  // mean per-sample L1 by observation phase
  double grad_norm = 0;
  double lr = 0;
  double seconds = 0;        // wall time of this optimizer step
};

// Masked mean action loss: pred, target (B, H, A), mask (B, H) -> scalar; also per-sample (B).
// `squared` = false: L1 (OFT's loss); true: squared error. `dims` (A, optional, 0/1) restricts
// the mean to the action dimensions that vary in the data: on a constant dimension the L1
// subgradient is ±1 noise at every step (the prediction is never exactly the constant) that
// drowns the rare informative targets of the varying ones.
torch::Tensor MaskedActionLoss(const torch::Tensor& pred, const torch::Tensor& target,
                               const torch::Tensor& mask, bool squared,
                               torch::Tensor* per_sample = nullptr,
                               const torch::Tensor& dims = {});
inline torch::Tensor MaskedL1(const torch::Tensor& pred, const torch::Tensor& target,
                              const torch::Tensor& mask, torch::Tensor* per_sample = nullptr,
                              const torch::Tensor& dims = {}) {
  return MaskedActionLoss(pred, target, mask, /*squared=*/false, per_sample, dims);
}

// Converts a loader batch into model inputs (memory left undefined).
model::VlaInput ToVlaInput(const data::StepBatch& batch, const model::Tokenizer& tokenizer,
                           const model::ModelConfig& config, torch::Device device);

// One loader batch as tensors.
struct TrainBatch {
  model::VlaInput input;    // memory left undefined
  torch::Tensor is_first;   // (B) uint8
  torch::Tensor target;     // (B, H, A) normalised actions
  torch::Tensor mask;       // (B, H)
  torch::Tensor action_dims;  // (A) 0/1: dimensions in the loss (undefined = all)
  bool squared_loss = false;  // TrainConfig::loss == "mse"
  std::vector<std::string> phases;
  torch::Tensor goal;         // (B, 3) privileged goal, m
  torch::Tensor goal_mask;    // (B) 1 where the goal is known and visible
  torch::Tensor weight;       // (B) per-sample action-loss weight (LoaderOptions::onset_weight)
  float goal_loss_weight = 0;  // TrainConfig::goal_loss_weight (needs model.goal_head)
  torch::Tensor objects;       // (B, K, 3) every object's place, m (K = LoaderOptions::object_slots)
  torch::Tensor objects_mask;  // (B, K) 1 where object k exists and is visible
  float object_loss_weight = 0;  // TrainConfig::object_loss_weight (needs model.object_slots)
  torch::Tensor object_uv;       // (B, K, N_img, 2) object k in image n (LoaderOptions::object_pixels)
  torch::Tensor object_uv_mask;  // (B, K, N_img) 1 where it is in view
  float heatmap_loss_weight = 0;  // TrainConfig::heatmap_loss_weight (needs model.keypoints)
  float heatmap_sigma = 0.06f;
  torch::Tensor cue;             // (B) int64 the episode's cue class (LoaderOptions::cue_classes)
  torch::Tensor cue_mask;        // (B) 1 where it is recorded
  float cue_loss_weight = 0;     // TrainConfig::cue_loss_weight (needs VlaOutput::cue_logits)
  float action_loss_weight = 1;  // TrainConfig::action_loss_weight
};
TrainBatch MakeTrainBatch(const data::StepBatch& batch, const model::Tokenizer& tokenizer,
                          const model::ModelConfig& config, torch::Device device);
// The loss dimensions of TrainBatch::action_dims: 1 where NormStats::VaryingActionDims.
torch::Tensor LossActionDims(const data::NormStats& stats, torch::Device device);

// The auxiliary goal loss: mean L1 in decimetres between the goal head's prediction and the
// privileged goal, over the samples with goal_mask 1 (0 when there are none).
torch::Tensor GoalLoss(const torch::Tensor& pred, const torch::Tensor& goal,
                       const torch::Tensor& goal_mask);
// The auxiliary object loss: the same for the object head, pred and objects (B, K, 3), mask (B, K).
torch::Tensor ObjectLoss(const torch::Tensor& pred, const torch::Tensor& objects,
                         const torch::Tensor& mask);

// The keypoint heatmap loss: map k of image n (k < K) against a Gaussian of std `sigma` (in the
// [-1, 1] frame) at object k's place uv[b, k, n], normalised over the map's cells: the mean over
// the samples with mask 1 of KL(target ‖ softmax) = Σ q (log q − log p) in nats (0 when the map
// is the target; 0 when no sample is masked in). log_probs (B, N, C, h, w) with C ≥ K, as
// VlaOutput::keypoint_log_probs; uv (B, K, N', 2) and mask (B, K, N') cover the first N' ≤ N
// images (the first frame of R3 carries no target).
torch::Tensor HeatmapLoss(const torch::Tensor& log_probs, const torch::Tensor& uv,
                          const torch::Tensor& mask, double sigma);

// The auxiliary cue loss: the mean over the samples with mask 1 of the cross-entropy (nats) of
// logits (B, C) against the class cue (B, int64); 0 when no sample is masked in. *hits, when
// given, gets per sample (B, detached) 1 where the sample is masked in and its largest logit is
// the cue, else 0.
torch::Tensor CueLoss(const torch::Tensor& logits, const torch::Tensor& cue,
                      const torch::Tensor& mask, torch::Tensor* hits = nullptr);

// One step of the recurrent loop: M_in = ApplyReset(memory, is_first, M_init); forward; loss;
// memory <- rule.Next(M', M_in) (not detached: the caller cuts the graph at window ends).
// loss = action_loss_weight · MaskedActionLoss (each sample's mask × its weight)
//        + goal_loss_weight · GoalLoss + object_loss_weight · ObjectLoss
//        + heatmap_loss_weight · HeatmapLoss + cue_loss_weight · CueLoss.
struct RecurrentStep {
  torch::Tensor memory_in;   // (B, m, D) what the model read
  torch::Tensor loss;        // scalar: weighted masked L1 (+ the weighted auxiliary losses)
  torch::Tensor goal_loss;   // scalar, detached; undefined when goal_loss_weight = 0
  torch::Tensor object_loss;  // scalar, detached; undefined when object_loss_weight = 0
  torch::Tensor heatmap_loss;  // scalar, detached; undefined when heatmap_loss_weight = 0
  torch::Tensor cue_loss;      // scalar, detached; undefined when cue_loss_weight = 0
  torch::Tensor cue_hits;      // (B): 1 where the top cue logit is the cue (with cue_loss)
  torch::Tensor per_sample;  // (B) detached
  torch::Tensor actions;     // (B, H, A)
};
RecurrentStep ForwardStep(model::VlaImpl& model, const WriteRule& rule, const TrainBatch& batch,
                          torch::Tensor& memory);

class Trainer {
 public:
  // Data parallel when `dp` is given, or when WORLD_SIZE > 1 in the environment.
  Trainer(const model::ModelConfig& model_config, const TrainConfig& config,
          std::shared_ptr<const data::EpisodePool> pool, const data::NormStats& stats,
          const model::Tokenizer& tokenizer, std::unique_ptr<DataParallel> dp = nullptr);

  // Runs optimizer steps until `config.steps` (or `max_steps` more when > 0). Calls
  // `on_step` after each. Writes metrics.jsonl and checkpoints under config.out.
  void Run(int64_t max_steps = 0, const std::function<void(const StepMetrics&)>& on_step = {});
  StepMetrics TrainStep();

  // Checkpoint directory <out>/step-<N> (atomic: written as a temp dir, then renamed) and
  // <out>/latest naming it. Only at optimizer-step boundaries (memory is detached there).
  std::string SaveCheckpoint();
  // Restores weights, optimizer state, loader state, memory and step from a checkpoint dir.
  void Resume(const std::string& checkpoint_dir);

  model::Vla& model() { return model_; }
  int64_t step() const { return step_; }
  const TrainConfig& config() const { return config_; }
  torch::Tensor memory() const { return memory_; }
  int rank() const { return dp_ ? dp_->rank() : 0; }
  int world() const { return dp_ ? dp_->world() : 1; }

 private:
  model::ModelConfig model_config_;
  TrainConfig config_;
  std::shared_ptr<const data::EpisodePool> pool_;
  data::NormStats stats_;
  torch::Tensor loss_dims_;  // LossActionDims(stats_)
  model::Tokenizer tokenizer_;
  torch::Device device_;
  model::Vla model_{nullptr};
  std::unique_ptr<DataParallel> dp_;  // null for one process
  std::unique_ptr<WriteRule> rule_;
  std::unique_ptr<data::Loader> loader_;
  std::unique_ptr<torch::optim::AdamW> optimizer_;
  std::vector<torch::Tensor> trainable_;
  std::vector<std::string> trainable_names_;
  torch::Tensor memory_;  // (B, m, D) carried across batches
  int64_t step_ = 0;
};

}  // namespace muvla::train
