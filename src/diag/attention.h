// Attention read-out for the diagnostics: which part of the sequence the action rows look at.
//
// The sequence of one sample (model/vla.h) is split into token groups, in order:
//   BOS | VIS (the image patches) | KP (the keypoint tokens) | PROPRIO | MEM | TEXT |
//   ACTION (the H·A placeholders and STOP) | PAD.
// Raw share: in one layer, the head-averaged attention of the action rows, summed over a
// group's columns and averaged over the action rows (the shares of a layer sum to 1).
// Rollout (Abnar & Zuidema 2020, the paper's residual factor 0.5): R = Â_L ⋯ Â_1 with
// Â_l = 0.5 · A_l + 0.5 · I (A_l head-averaged); the action rows of R summed per group say how
// much of what reaches the action read-out comes from each group's *input* tokens. MEM there is
// the recurrent state M_t the step read.
#pragma once

#include <array>
#include <string>
#include <vector>

#include <torch/torch.h>

#include "model/config.h"

namespace muvla::diag {

enum TokenGroup { kBos = 0, kVis, kKeypoint, kProprio, kMemory, kText, kAction, kPad, kNumGroups };
// "BOS", "VIS", "KP", "PROPRIO", "MEM", "TEXT", "ACTION", "PAD"
const char* TokenGroupName(int group);

// Each position's group for a sample with `text_len` prompt tokens in a sequence of `length`
// positions (throws when the layout does not fit `length`).
std::vector<int> TokenGroups(const model::ModelConfig& config, int64_t text_len, int64_t length);

struct AttentionShares {
  std::vector<std::array<double, kNumGroups>> raw;  // per layer
  std::array<double, kNumGroups> rollout{};         // through every layer
};

// `layers`: per backbone layer the attention of one sample, (h, L, L) (rows: queries);
// `groups`: TokenGroups of that sample. The action rows are the positions in group ACTION.
AttentionShares ActionAttentionShares(const std::vector<torch::Tensor>& layers,
                                      const std::vector<int>& groups);

// The rollout matrix R (L, L) of `layers` (each (h, L, L)), residual factor 0.5.
torch::Tensor AttentionRollout(const std::vector<torch::Tensor>& layers);

}  // namespace muvla::diag
