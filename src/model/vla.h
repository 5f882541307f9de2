// Vla: the OpenVLA-OFT-style policy with μVLA memory tokens (vla-model.md §2, §4, §10).
//
// Per-step sequence (per sample i, n_i = its number of prompt tokens):
//   BOS | vision: N_img × (S/p)² patch tokens | N_img × C keypoint tokens (config.keypoints) |
//   PROPRIO | MEM × m | TEXT × n_i |
//   ACTION × H·A (zero vectors, or learned queries) | STOP | pad ...
// positions 0..L−1 (RoPE). Attention mask (MaskMode::kCustom, the memory-action guard): every
// context row (BOS … TEXT) is blocked from the ACTION and STOP columns; ACTION/STOP rows see
// everything; pad columns are blocked for every row; the boundary is computed per sample.
// MaskMode::kFull: key padding only (OFT). The head reads the final-norm hidden states one
// position left of each action placeholder (last prompt token, placeholders 1..H·A−1), groups
// them per chunk step (B, H, A·D) and maps them through an MLPResNet to (B, H, A).
// The new memory is the final-norm hidden state at the memory positions × memory_write_scale.
//
// Memory is an explicit value: forward takes M (B, m, D) and returns M' (B, m, D); the module
// only owns the learnable M_init (m, D). m = 0 gives the memoryless baseline.
#pragma once

#include <torch/torch.h>

#include "model/config.h"
#include "model/layers.h"

namespace muvla::model {

struct VlaInput {
  torch::Tensor images;    // (B, N_img, 3, S, S) float in [0, 1]; the first frame (R3) last
  torch::Tensor proprio;   // (B, P) normalised
  torch::Tensor text;      // (B, T) int64 prompt ids (no BOS), right-padded with Tokenizer::kPad
  torch::Tensor text_len;  // (B) int64, 1 <= n_i <= T
  torch::Tensor memory;    // (B, m, D) recurrent state (M_init after a reset)
  torch::Tensor action_inputs;  // optional (B, H·A, D) replacing the zero placeholders (tests)
};

struct VlaOutput {
  torch::Tensor actions;  // (B, H, A) normalised
  torch::Tensor memory;   // (B, m, D) the write for the next step
  torch::Tensor hidden;   // (B, L, D) final-norm hidden states
  torch::Tensor inputs;   // (B, L, D) the input sequence (embeddings) entering the backbone
  torch::Tensor context_length;  // (B) int64 num_context_i (BOS … TEXT)
  torch::Tensor goal;     // (B, 3) the goal head's prediction (config.goal_head), else undefined
  torch::Tensor goal_weights;  // (B, K) config.goal_pointer: the softmax over the objects
  // (B, C) the cue head's logits (config.cue_classes = C); without a cue head but with
  // goal_pointer, the pointer's K logits; else undefined
  torch::Tensor cue_logits;
  torch::Tensor objects;  // (B, K, 3) the object head's positions (config.object_slots = K > 0)
  torch::Tensor object_keypoints;  // (B, K, N_img, 2) its expected grid (u, v) per image
  torch::Tensor keypoints;  // (B, N_img, C, 2) the keypoint encoder's (x, y) (config.keypoints)
  torch::Tensor keypoint_presence;  // (B, N_img, C) how peaked each map is (keypoint_presence)
  // (B, N_img, C, h, w) each map's log-softmax over its h × w = (S/2)² grid (row y, column x;
  // cell (y, x)'s centre at ((x + 0.5) / w · 2 − 1, (y + 0.5) / h · 2 − 1)), in the model dtype
  torch::Tensor keypoint_log_probs;
};

class VlaImpl : public torch::nn::Module {
 public:
  explicit VlaImpl(const ModelConfig& config);
  VlaOutput forward(const VlaInput& input);

  // M_init broadcast to (B, m, D), in the graph (the only path of its gradient).
  torch::Tensor InitialMemory(int64_t batch) const;
  // The additive attention mask (B, 1, L, L) for the given per-sample text lengths.
  torch::Tensor BuildMask(const torch::Tensor& text_len, int64_t text_tokens) const;
  // Sequence layout helpers.
  int64_t sequence_length(int64_t text_tokens) const;
  int64_t memory_offset() const { return config_.prefix_tokens(); }

  // LoRA: with lora_rank > 0 only adapters, the heads, the proprio projector, the keypoint
  // encoder and M_init train; everything else is frozen. MergeLora folds every adapter into its base weight.
  void ConfigureTrainable();
  void MergeLora();
  void KeepAttention(bool keep);
  std::vector<torch::Tensor> LastAttention() const;  // per backbone layer (B, h, L, L)

  const ModelConfig& config() const { return config_; }

  // Decoding rule of the goal pointer (config.goal_pointer): off, the goal is the softmax blend
  // of the places Σ_k w_k · objects_k (training and default evaluation); on, it is the place of
  // the most likely object, argmax_k w_k, so an uncertain pointer picks one candidate instead of
  // steering between two neighbours. No gradient flows through the choice. An evaluation
  // option (`muvla eval --hard-goal`), not part of the checkpoint.
  void set_hard_goal(bool on);
  bool hard_goal() const { return hard_goal_; }
  // ModelConfig::compute: the dtype of every product from now on ("float32" | "bfloat16").
  void set_compute(const std::string& compute);

 private:
  torch::Tensor EncodeImages(const torch::Tensor& images);  // (B, N, 3, S, S) -> (B, N·np, D)
  torch::Tensor Head(const torch::Tensor& x);                // (B, H, A·D) -> (B, H, A)
  // (B, N, 3, S, S) -> each keypoint token's input (B, N, C, keypoint_inputs()): (x, y) in
  // [-1, 1]² (x right, y down), then with keypoint_presence the presence in [0, 1], then with
  // keypoint_features the pooled conv features; *log_probs gets each map's log-softmax
  torch::Tensor Keypoints(const torch::Tensor& images, torch::Tensor* log_probs);

  ModelConfig config_;
  // vision
  LoraLinear patch_embed_{nullptr};  // vit_stem = "patch"
  torch::nn::ModuleList vit_stem_{nullptr};  // vit_stem = "conv": 3×3 stride-2 convs, then 1×1
  torch::Tensor vit_pos_;  // (np, vit_width) learned 2-D positions (flattened grid)
  torch::nn::ModuleList vit_blocks_;
  torch::nn::LayerNorm vit_norm_{nullptr};
  LoraLinear proj1_{nullptr}, proj2_{nullptr}, proj3_{nullptr};
  // keypoint tokens (config.keypoints > 0)
  torch::nn::Conv2d kp_conv1_{nullptr}, kp_conv2_{nullptr}, kp_conv3_{nullptr};
  LoraLinear kp_tok1_{nullptr}, kp_tok2_{nullptr};
  torch::Tensor kp_id_;        // (num_cameras·C, D)
  torch::Tensor kp_first_id_;  // (1, D), R3 only: the first frame's offset to camera 0's ids
  torch::Tensor kp_log_temp_;  // (C) log inverse temperature per map
  RmsNorm kp_norm_{nullptr};
  // proprio, text, memory
  LoraLinear proprio1_{nullptr}, proprio2_{nullptr};
  torch::nn::Embedding embed_{nullptr};
  torch::Tensor memory_init_;  // (m, D)
  torch::Tensor action_query_;  // (H·A, D) when config.action_queries, else undefined
  bool hard_goal_ = false;      // set_hard_goal
  torch::ScalarType compute_ = torch::kFloat32;  // set_compute
  // backbone
  torch::nn::ModuleList blocks_;
  std::vector<Block> block_list_;
  RmsNorm final_norm_{nullptr};
  RmsNorm vision_norm_{nullptr};  // config.vision_norm: on the projected vision tokens
  // head
  torch::nn::LayerNorm head_in_norm_{nullptr};  // config.readout_norm == "layer", else ..._bn_
  torch::nn::BatchNorm1d head_in_bn_{nullptr};
  LoraLinear head_in_{nullptr};
  torch::nn::ModuleList head_norms_, head_fcs_;
  torch::nn::LayerNorm head_out_norm_{nullptr};
  LoraLinear head_out_{nullptr};
  // goal head (config.goal_head)
  torch::nn::LayerNorm head_goal_norm_{nullptr};
  torch::nn::BatchNorm1d head_goal_bn_{nullptr};
  LoraLinear head_goal1_{nullptr}, head_goal2_{nullptr};
  torch::nn::LayerNorm head_goal_mem_norm_{nullptr};  // config.goal_reads_memory
  LoraLinear head_goal_mem_{nullptr};
  LoraLinear head_goal_in_{nullptr};  // config.goal_to_action
  // cue head (config.cue_classes)
  torch::nn::LayerNorm head_cue_norm_{nullptr};
  LoraLinear head_cue1_{nullptr}, head_cue2_{nullptr};
  // object head (config.object_slots)
  torch::nn::LayerNorm head_obj_norm_{nullptr};
  LoraLinear head_obj_score_{nullptr}, head_obj1_{nullptr}, head_obj2_{nullptr};
  torch::Tensor grid_uv_;  // (np, 2) each patch's (u, v) centre in [-1, 1] (not saved)
};
TORCH_MODULE(Vla);

// Applies the reset operator (paper Eq. "ApplyReset"): slot b gets M_init if is_first[b],
// else memory[b]. memory (B, m, D), is_first (B) bool; gradient reaches M_init only through
// the reset slots.
torch::Tensor ApplyReset(const torch::Tensor& memory, const torch::Tensor& is_first,
                         const torch::Tensor& memory_init_batch);

}  // namespace muvla::model
