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
#include "train/loss_terms.h"
#include "train/train_batch.h"
#include "train/train_config.h"
#include "train/write_rule.h"

namespace muvla::train {

struct StepMetrics {
  int64_t step = 0;          // optimizer steps done
  double loss = 0;           // the objective: mean over the step's batches of Σ weight · term
  // each term's unweighted mean over the step's batches, by name (loss_terms.h): "action" (the
  // masked action L1, always), and "goal" (dm), "objects" (dm), "heatmap" (nats) and "cue"
  // (nats) when their weight is > 0
  std::map<std::string, double> terms;
  double loss_step0 = 0;     // action L1 of chunk step 0 only (the executed action)
  double cue_accuracy = 0;   // fraction of those whose top cue logit is the cue (0 if off)
  // the same over the samples whose phase is not "cue": the cue is off screen, so a right
  // answer comes from memory (the cue phase's own samples can read it from the images)
  double cue_accuracy_unseen = 0;
  std::map<std::string, double> loss_by_phase;  // mean per-sample L1 by observation phase
  double grad_norm = 0;
  double lr = 0;
  double seconds = 0;        // wall time of this optimizer step
};

// One step of the recurrent loop: M_in = ApplyReset(memory, is_first, M_init); forward; loss;
// memory <- rule.Next(M', M_in) (not detached: the caller cuts the graph at window ends).
// loss = ComputeObjective (loss_terms.h): Σ over the terms of TrainBatch::loss_weights[name] ·
// value, the action term's mask times each sample's weight.
struct RecurrentStep {
  torch::Tensor memory_in;   // (B, m, D) what the model read
  torch::Tensor loss;        // scalar: the weighted sum of the terms (in the graph)
  std::vector<LossValue> terms;  // each term that took part, with its weight and value (detached)
  torch::Tensor cue_hits;    // (B): 1 where the top cue logit is the cue (with the cue term)
  torch::Tensor per_sample;  // (B) detached action loss
  torch::Tensor actions;     // (B, H, A)
  // the value of term `name` (detached), undefined when it did not take part
  torch::Tensor Term(const std::string& name) const;
};
RecurrentStep ForwardStep(model::VlaImpl& model, const WriteRule& rule, const TrainBatch& batch,
                          torch::Tensor& memory);

// Loads the weights of checkpoint `dir` into `model` for --init. A tensor whose shape differs
// between the file and the model is an error naming each one, unless it is memory_init or
// `allow_fresh` (TrainConfig::init_fresh) covers it; a tensor the file lacks starts fresh when it
// belongs to a module a condition adds (auxiliary heads, keypoint encoder, vision_norm,
// memory_init). Returns the tensors left fresh, each as "name (file shape / absent, model shape)".
std::vector<std::string> InitFrom(model::VlaImpl& model, const std::string& dir,
                                  const std::vector<std::string>& allow_fresh, bool lora);

class Trainer {
 public:
  // Data parallel when `dp` is given, or when WORLD_SIZE > 1 in the environment.
  Trainer(const model::ModelConfig& model_config, const TrainConfig& config,
          std::shared_ptr<const data::EpisodePool> pool, const data::NormStats& stats,
          const model::Tokenizer& tokenizer, std::unique_ptr<DataParallel> dp = nullptr);

  // Runs optimizer steps until `config.steps` (or `max_steps` more when > 0). Calls
  // `on_step` after each. Writes metrics.jsonl and checkpoints under config.out. When a stop
  // signal has arrived (core::StopSignals; on any rank), saves a checkpoint after the step and
  // throws core::Interrupted.
  void Run(int64_t max_steps = 0, const std::function<void(const StepMetrics&)>& on_step = {});
  StepMetrics TrainStep();

  // Checkpoint directory <out>/step-<N> (atomic: written as a temp dir, then renamed) and
  // <out>/latest naming it. Only at optimizer-step boundaries (memory is detached there).
  std::string SaveCheckpoint();
  // The stop signal received (0: none); data parallel: the same on every rank.
  int StopRequested();
  // Restores weights, optimizer state, loader state, memory and step from a checkpoint dir.
  void Resume(const std::string& checkpoint_dir);

  model::Vla& model() { return model_; }
  int64_t step() const { return step_; }
  const TrainConfig& config() const { return config_; }
  const std::vector<std::string>& init_fresh() const { return init_fresh_; }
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
  std::string init_from_;                // the --init checkpoint dir ("" without one)
  std::vector<std::string> init_fresh_;  // its tensors left fresh (InitFrom), for trainer.json
  torch::Tensor memory_;  // (B, m, D) carried across batches
  int64_t step_ = 0;
};

}  // namespace muvla::train
