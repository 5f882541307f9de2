// Checkpoint directories. Layout of <out>/step-<N>/:
//   model.safetensors      weights (every parameter and buffer by name; Python-readable)
//   optimizer.safetensors  AdamW state: "<param>.exp_avg", "<param>.exp_avg_sq", "<param>.step"
//   state.safetensors      trainer state tensors ("memory": (B, m, D) at the window boundary)
//   trainer.json           step, loader state
//   config.json            {"model": ModelConfig, "train": TrainConfig} fully resolved
//   stats.json             normalisation statistics (q01/q99 ...)
//   tokenizer.json         the vocabulary
// A directory is complete or absent: it is written as "<name>.tmp.<pid>" and renamed.
#pragma once

#include <string>

#include <torch/torch.h>

#include "data/stats.h"
#include "model/config.h"
#include "model/tokenizer.h"
#include "model/vla.h"
#include "train/train_config.h"

namespace muvla::train {

constexpr const char* kCheckpointFormat = "muvla-checkpoint";
constexpr int kCheckpointVersion = 1;

struct LoadedCheckpoint {
  std::string dir;
  model::ModelConfig model_config;
  TrainConfig train_config;
  data::NormStats stats;
  model::Tokenizer tokenizer;
  model::Vla model{nullptr};
  int64_t step = 0;
  std::string weights_sha256;
};

// Resolves a path that is either a checkpoint dir or a run dir with a "latest" file.
std::string ResolveCheckpoint(const std::string& path);
// The checkpoint directory <path>/latest names when it is complete (model.safetensors), else "".
std::string ResolveCheckpointOrEmpty(const std::string& path);
// Loads weights + metadata for inference (model in eval mode, no grad). Errors name the file.
LoadedCheckpoint LoadCheckpoint(const std::string& path);

}  // namespace muvla::train
