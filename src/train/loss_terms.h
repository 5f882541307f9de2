// The training objective as a list of named terms. Each term reads the model's output and the
// batch fields it names, and has its weight in TrainConfig. ForwardStep sums weight × value
// over the terms; the trainer logs each value on its own (metrics.jsonl: loss_<name>). A new
// term is one LossTermDef in LossTerms() (loss_terms.cc) plus its weight in TrainConfig.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "data/dataset.h"
#include "model/vla.h"
#include "train/train_batch.h"
#include "train/train_config.h"

namespace muvla::train {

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

// What a term leaves beside its value: the action term its per-sample loss, the cue term its
// per-sample hits (both (B), detached).
struct TermExtras {
  torch::Tensor per_sample;
  torch::Tensor cue_hits;
};

struct LossTermDef {
  const char* name;        // metrics.jsonl key loss_<name>; TrainBatch::loss_weights key
  const char* label;       // in the progress line
  const char* weight_key;  // train.<weight_key>, the TrainConfig field `weight`
  float TrainConfig::*weight;
  const char* reads;       // the batch fields and model outputs it reads (for docs and errors)
  // What the simulator tells the term that a deployed policy does not see: "perception" (where
  // things are), "answer" (what to remember), or null (the demonstrations' actions only).
  // Released runs list their privileged terms by this (docs/FORMATS.md §7).
  const char* privileged;
  // Whether an episode records what the term reads (null: nothing needed). Some episode of
  // train.data must; `info_what` says what that is in the error.
  bool (*recorded)(const data::Episode& episode);
  const char* info_what;
  // Checks the model config for what the term needs and sets the loader options that fill its
  // batch fields (null: nothing to do). Called only for a weight > 0.
  void (*configure)(const model::ModelConfig& model, const TrainConfig& train,
                    data::LoaderOptions& loader);
  // The term's value (scalar, in the graph). Checks that the model output and the batch carry
  // what it reads, naming the missing one.
  torch::Tensor (*value)(const model::VlaOutput& out, const TrainBatch& batch, TermExtras& extras);
};

// Every term, the action loss first. The action term is computed at any weight (its per-sample
// value is logged by phase); the others only with a weight > 0.
const std::vector<LossTermDef>& LossTerms();

// The privileged auxiliary losses a train config (its JSON, config.json's "train") trains with
// (weight > 0), by what the simulator tells them (LossTermDef::privileged):
//   {"perception": [weight keys...], "answer": [...]}
// (released runs' manifests, docs/FORMATS.md §7; the diagnostics report).
nlohmann::json AuxiliarySignals(const nlohmann::json& train);
// TrainBatch::loss_weights from the config: every term's weight.
std::map<std::string, float> LossWeightsOf(const TrainConfig& config);

// One term's value in a step: the weight it had and its value (detached).
struct LossValue {
  std::string name;
  float weight = 0;
  torch::Tensor value;
};

// The objective of one batch: Σ weight · value over the terms (in the graph), the value of
// each term that took part, and the extras.
struct Objective {
  torch::Tensor total;
  std::vector<LossValue> terms;
  TermExtras extras;
};
Objective ComputeObjective(const model::VlaOutput& out, const TrainBatch& batch);

}  // namespace muvla::train
