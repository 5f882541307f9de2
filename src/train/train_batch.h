// TrainBatch: one loader batch (data::StepBatch) as the tensors the model and the loss terms
// read, and the conversions that build it.
#pragma once

#include <map>
#include <string>
#include <vector>

#include <torch/torch.h>

#include "data/dataset.h"
#include "model/tokenizer.h"
#include "model/vla.h"

namespace muvla::train {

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
  torch::Tensor end_goal;       // (B, 3) the demonstration's final tcp place, m (LoaderOptions::end_goal)
  torch::Tensor end_goal_mask;  // (B) 1 at the decision steps
  torch::Tensor objects;       // (B, K, 3) every object's place, m (K = LoaderOptions::object_slots)
  torch::Tensor objects_mask;  // (B, K) 1 where object k exists and is visible
  torch::Tensor object_uv;       // (B, K, N_img, 2) object k in image n (LoaderOptions::object_pixels)
  torch::Tensor object_uv_mask;  // (B, K, N_img) 1 where it is in view
  float heatmap_sigma = 0.06f;   // TrainConfig::heatmap_sigma
  torch::Tensor cue;             // (B) int64 the episode's cue class (LoaderOptions::cue_classes)
  torch::Tensor cue_mask;        // (B) 1 where it is recorded
  // The weight of each term of the objective (loss_terms.h), by term name; a term that is
  // absent weighs 0. LossWeightsOf(TrainConfig) gives the configured ones.
  std::map<std::string, float> loss_weights{{"action", 1.0f}};
  float LossWeight(const std::string& term) const {
    auto it = loss_weights.find(term);
    return it == loss_weights.end() ? 0.0f : it->second;
  }
};
TrainBatch MakeTrainBatch(const data::StepBatch& batch, const model::Tokenizer& tokenizer,
                          const model::ModelConfig& config, torch::Device device);
// The loss dimensions of TrainBatch::action_dims: 1 where NormStats::VaryingActionDims.
torch::Tensor LossActionDims(const data::NormStats& stats, torch::Device device);

}  // namespace muvla::train
